"""The report stage of ``trms diagnose`` against its own fixed part, measured in the same run.

    python -m trms bench --report-stage [--seconds 20] [--rounds 5]

The report stage writes the augmented FMU (then an fmpy replay of it checks the reported
numbers) and the documents (plots, report.md, report.html, report.json). The FMU part does not
depend on how the documents look, so it is the baseline: the figure is the median over ``rounds``
of documents seconds / FMU seconds, each pair run back to back on one analysis of the first
``seconds`` of the bundled demo log. Run at two commits, the two ratios compare the documents'
cost without a wall-clock figure that depends on how busy the machine is.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from trms.data.logs import Log, load_log
from trms.tools.bench.config import log


@dataclass(frozen=True)
class ReportStageResult:
    samples: int
    fmu_seconds: tuple[float, ...]
    document_seconds: tuple[float, ...]

    @property
    def ratio(self) -> float:
        """Median over rounds of documents / FMU."""
        return statistics.median(d / f for d, f in zip(self.document_seconds, self.fmu_seconds))

    def lines(self) -> list[str]:
        fmu, docs = statistics.median(self.fmu_seconds), statistics.median(self.document_seconds)
        return [f"report stage on {self.samples} samples, {len(self.fmu_seconds)} rounds (medians):",
                f"  augmented FMU (baseline: write + fmpy check) {fmu:8.2f} s",
                f"  documents (plots, Markdown, HTML, JSON)     {docs:8.2f} s",
                f"  ratio documents / FMU                        {self.ratio:8.3f}"]


def _head(lg: Log, seconds: float) -> Log:
    n = round(seconds / lg.dt) + 1
    return Log(lg.time[:n], {c: v[:n] for c, v in lg.channels.items()}, lg.source, list(lg.notes), lg.config)


def report_stage(seconds: float = 20.0, rounds: int = 5) -> ReportStageResult:
    """Analyse the first ``seconds`` of the demo log once, then time the FMU part and the
    documents of the report stage ``rounds`` times each, back to back."""
    from trms.data.synth import default_log_path
    from trms.pipeline import diagnose

    lg = _head(load_log(default_log_path()), seconds)
    log.info("report stage: analysing %d samples of the demo log", len(lg))
    analysis = diagnose.analyse(lg, 0.6, 3, lambda event: None, diagnose.StageTimes())
    fmu_s: list[float] = []
    doc_s: list[float] = []
    for k in range(rounds):
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            start = time.perf_counter()
            _, deviation = diagnose.augmented_fmu(analysis, folder)
            middle = time.perf_counter()
            diagnose.documents(analysis, folder, folder, deviation, diagnose.StageTimes(), middle)
            fmu_s.append(middle - start)
            doc_s.append(time.perf_counter() - middle)
        log.info("report stage round %d: FMU %.2f s, documents %.2f s", k + 1, fmu_s[-1], doc_s[-1])
    return ReportStageResult(len(lg), tuple(fmu_s), tuple(doc_s))
