"""One short sentence a user can act on for each candidate of a diagnosis.

Discovery records every candidate's full reason in ``report.json`` (``candidates[i]["reason"]``:
the acceptance rules that failed, with their numbers, joined by ``"; "``, or the error of a fit
that failed, which may quote parameter dicts and bounds). A candidate may also carry its own
``summary`` sentence, which the report shows as it is. Otherwise :func:`short_reason` derives one
from ``reason``: the most important rule that failed, in words, with at most one number and
never a dict or bound arithmetic; a reason it does not know becomes :data:`GENERIC`.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

#: The sentence for a reason none of the patterns knows.
GENERIC = "rejected: see report.json for the details"

_NUMBER = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?|inf|nan)"
_NAME = r"([A-Za-z_][A-Za-z0-9_]*)"


@dataclass(frozen=True)
class _Pattern:
    regex: re.Pattern[str]
    sentence: Callable[[re.Match[str]], str]


def _pct(text: str) -> str:
    return f"{float(text):.0f} %" if abs(float(text)) >= 1 else f"{float(text):.1f} %"


def _sig(text: str) -> str:
    return f"{float(text):.1f}"


def _p(regex: str, sentence: Callable[[re.Match[str]], str]) -> _Pattern:
    return _Pattern(re.compile(regex), sentence)


#: In order of importance: the first that matches one of a reason's parts is the sentence.
_PATTERNS: tuple[_Pattern, ...] = (
    _p(r"^accepted: held-out RMSE -" + _NUMBER + r" % \(" + _NUMBER + " standard errors",
       lambda m: f"accepted: it cuts the held-out error by {_pct(m[1])} ({_sig(m[2])} standard errors)"),
    _p(r"^the baseline held-out residual is already consistent with noise",
       lambda m: "nothing left to explain: the residual was already consistent with noise"),
    _p(r"^not observable in this log", lambda m: "not observable in this log: its axis is locked, its input is zero, or it needs a cable"),
    _p(r"^output-error fit failed: .*outside its bounds",
       lambda m: "the fit could not start: a start value lies outside the fit's bounds"),
    _p(r"^output-error fit failed: (simulation failed|simulation returned non-finite)",
       lambda m: "the fit did not converge: the model could not be simulated at a trial value"),
    _p(r"^(output-error fit failed|refit of .* failed)", lambda m: "the fit did not converge from any start"),
    _p(r"^grid prescreen: no start value", lambda m: "no start value on its grid fits better than the baseline"),
    _p(r"^weak-form prescreen: t = " + _NUMBER,
       lambda m: f"the residual torque has the wrong sign for it (its weak-form t is {_sig(m[1])})"),
    _p(r"^no library term has a determined", lambda m: "no term of the generic library is determined by this log"),
    _p(r"^passes, but " + _NAME + " improves", lambda m: f"passes every rule, but {m[1]} improves the held-out error more"),
    _p(r"^explains no better than the catalog effect " + _NAME,
       lambda m: f"explains the data no better than {m[1]}, and the catalog effect is preferred"),
    _p(r"^held-out RMSE improvement " + _NUMBER + r" % < " + _NUMBER + " %",
       lambda m: f"its held-out gain ({_pct(m[1])}) is below the {_pct(m[2])} threshold"),
    _p(r"^held-out MSE decrease " + _NUMBER + " standard errors < " + _NUMBER,
       lambda m: f"its held-out gain ({_sig(m[1])} standard errors) could be chance (needs {float(m[2]):g})"),
    _p(r"^switching the effect off",
       lambda m: "the gain comes from refitting the nominal parameters, not from the effect"),
    _p(r"^BIC does not decrease", lambda m: "the better fit does not pay for the extra parameters (BIC does not fall)"),
    _p(r"^" + _NAME + ": " + _NAME + " = \\S+ outside the plausible range",
       lambda m: f"its fitted {m[2]} lies outside the plausible range"),
    _p(r"^relative standard error " + _NUMBER,
       lambda m: "its value is not determined by the log (standard error above half the value)"),
    _p(r"^\|corr\(" + _NAME + ", " + _NAME + r"\)\| = " + _NUMBER,
       lambda m: f"{m[1]} cannot be told apart from the accepted {m[2]} (correlation {float(m[3]):.2f})"),
)


def short_reason(reason: str) -> str:
    """The most important part of a discovery reason as one short sentence (:data:`GENERIC`
    when no pattern knows any part): of several failed rules, the first in :data:`_PATTERNS`'
    order; the others stay in report.json."""
    parts = [p.strip() for p in reason.split("; ") if p.strip()] if "failed:" not in reason else [reason.strip()]
    found: list[tuple[int, str]] = []
    for part in parts:
        for rank, pattern in enumerate(_PATTERNS):
            match = pattern.regex.search(part)
            if match:
                found.append((rank, pattern.sentence(match)))
                break
    if not found:
        return GENERIC
    return min(found)[1]


def candidate_reason(candidate: Mapping[str, object]) -> str:
    """The sentence shown for a candidate: its own ``summary`` when it has one (other than the
    full reason, which discovery writes there when it has no short one), else
    :func:`short_reason` of its ``reason``."""
    summary, reason = candidate.get("summary"), candidate.get("reason")
    if isinstance(summary, str) and summary.strip() and summary != reason:
        return summary.strip()
    return short_reason(reason) if isinstance(reason, str) else GENERIC
