"""Static friction fitted as its excess over the Coulomb level.

The core asks ``f_s = 0`` (off) or ``f_s >= f_c`` on each axis (the Stribeck term of eqs.
(22)-(23), ``(f_s - f_c) exp(-(q'/v_s)^2) tanh(q'/v_c)``, trms_core.c). A fit that frees both the
Coulomb level ``f_c`` and the static level ``f_s`` of one axis can move ``f_c`` past ``f_s``, and
the core then refuses the trial point. So such a fit works on the excess ``df_s = f_s - f_c >= 0``
instead of ``f_s``, as the 1-DOF pitch fit does (:data:`trms.identify.tras.experiments.
CALIBRATION_ONLY`). The coordinates are linear in each other, ``f_s = f_c + df_s``:

- the model sees ``f_s`` (:meth:`Excess.to_model`);
- the analytic sensitivities follow by the chain rule: ``dy/d(df_s) = dy/df_s`` and ``dy/df_c`` at
  fixed excess is ``dy/df_c + dy/df_s`` (:meth:`Excess.sensitivity`);
- the result is turned back to ``f_s``, with the covariance ``A C A^T`` of the linear map
  (:meth:`Excess.result`).

A fit that frees only one of the two is left as it is: its bounds keep ``f_s`` above the fixed
``f_c`` (``trms.model.effects.catalog``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from trms.identify.fitting import FitResult, SensitivityModel

#: Static friction level -> the Coulomb level of its axis (modelDescription.xml names).
STATIC_OVER_COULOMB: dict[str, str] = {"f_spsi": "f_cpsi", "f_sphi": "f_cphi"}
#: The smallest excess a fit starts from, relative to the Coulomb level (log space needs > 0).
MIN_START = 1e-3


def excess_name(static: str) -> str:
    """The fitted name of a static level's excess (f_spsi -> df_spsi)."""
    return "d" + static


@dataclass(frozen=True)
class Excess:
    """The static levels of ``names`` fitted as excesses (``pairs``: static -> Coulomb level)."""

    pairs: Mapping[str, str]

    @classmethod
    def of(cls, names: Sequence[str]) -> Excess:
        chosen = set(names)
        return cls({s: c for s, c in STATIC_OVER_COULOMB.items() if s in chosen and c in chosen})

    def __bool__(self) -> bool:
        return bool(self.pairs)

    def fit_name(self, name: str) -> str:
        return excess_name(name) if name in self.pairs else name

    def fit_names(self, names: Sequence[str]) -> list[str]:
        return [self.fit_name(n) for n in names]

    def _by_fit_name(self) -> dict[str, str]:
        return {excess_name(s): s for s in self.pairs}

    def start(self, x0: Mapping[str, float]) -> dict[str, float]:
        """Start values in fit coordinates: each excess at least MIN_START of its Coulomb level."""
        out = {self.fit_name(n): float(v) for n, v in x0.items()}
        for s, c in self.pairs.items():
            f_c = float(x0[c])
            out[excess_name(s)] = max(float(x0[s]) - f_c, MIN_START * abs(f_c), 1e-12)
        return out

    def admissible(self, x0: Mapping[str, float]) -> dict[str, float]:
        """Start values in the core's parameters with each static level at least its Coulomb level
        plus MIN_START of it (a start clipped into the Coulomb level's bounds can pass the static
        level it had)."""
        out = dict(x0)
        for s, c in self.pairs.items():
            out[s] = max(float(out[s]), float(out[c]) * (1.0 + MIN_START))
        return out

    def bounds(self, bounds: Mapping[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        """Bounds in fit coordinates: an excess from 0 to the static level's upper bound."""
        out = {self.fit_name(n): b for n, b in bounds.items()}
        for s in self.pairs:
            out[excess_name(s)] = (0.0, bounds.get(s, (0.0, math.inf))[1])
        return out

    def to_model(self, values: Mapping[str, float]) -> dict[str, float]:
        """Fit coordinates -> the core's: ``f_s = f_c + df_s``."""
        back = self._by_fit_name()
        out = {back.get(n, n): float(v) for n, v in values.items()}
        for s, c in self.pairs.items():
            out[s] = out[c] + float(values[excess_name(s)])
        return out

    def simulator(self, simulate: Callable[[Mapping[str, float]], np.ndarray]) -> Callable[[Mapping[str, float]], np.ndarray]:
        return lambda values: simulate(self.to_model(values))

    def sensitivity(self, sensitivity: SensitivityModel | None,
                    analytic: Sequence[str]) -> tuple[SensitivityModel | None, tuple[str, ...]]:
        """The sensitivity model in fit coordinates and the fitted names it covers. A pair of which
        only one member has an analytic column gets both by differences (its column alone is not
        the one at fixed excess)."""
        covered = tuple(analytic)
        if sensitivity is None:
            return None, ()
        index = {n: j for j, n in enumerate(covered)}
        whole = {s: c for s, c in self.pairs.items() if s in index and c in index}
        keep = [n for n in covered if not ((n in self.pairs or n in self.pairs.values())
                                           and n not in whole and n not in whole.values())]
        if not keep:
            return None, ()
        columns = [index[n] for n in keep]

        def run(values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
            y, jac = sensitivity(self.to_model(values))
            out = jac.copy()
            for s, c in whole.items():
                out[..., index[c]] = jac[..., index[c]] + jac[..., index[s]]
            return y, out[..., columns]

        return run, tuple(self.fit_name(n) for n in keep)

    def result(self, fitted: FitResult) -> FitResult:
        """A fit in fit coordinates as one of the core's parameters: values, standard errors,
        covariance and correlation of ``f_s = f_c + df_s`` (the map is linear, so exact). Flags of
        an excess move to its static level with the excess named; :meth:`FitResult.derived` is not
        available on the result (its coordinates were the excesses')."""
        back = self._by_fit_name()
        names = tuple(back.get(n, n) for n in fitted.names)
        index = {n: i for i, n in enumerate(fitted.names)}
        cov = np.array(fitted.covariance, dtype=float)
        for s, c in self.pairs.items():  # rows, then columns, of A C A^T
            cov[index[excess_name(s)], :] += cov[index[c], :]
        for s, c in self.pairs.items():
            cov[:, index[excess_name(s)]] += cov[:, index[c]]
        cov = np.where(np.isnan(cov), np.inf, cov)
        values = self.to_model(fitted.values)
        se = np.sqrt(np.abs(np.diag(cov)))
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(se, se)
        corr = np.where(np.isfinite(corr), corr, 0.0)
        np.fill_diagonal(corr, 1.0)
        stderr = dict(zip(names, map(float, se)))
        relative = dict(fitted.relative_stderr)
        for s in self.pairs:
            relative.pop(excess_name(s), None)
            relative[s] = stderr[s] / abs(values[s]) if values[s] else math.inf
        flags = {back.get(n, n): (f"excess {n} over {self.pairs[back[n]]}: {text}" if n in back else text)
                 for n, text in fitted.flags.items()}
        return dataclasses.replace(
            fitted, names=names, values={n: values[n] for n in names}, stderr=stderr,
            stderr_ar1={n: v * fitted.inflation for n, v in stderr.items()},
            relative_stderr={n: relative[n] for n in names}, covariance=cov, correlation=corr, flags=flags,
            log_space=tuple(back.get(n, n) for n in fitted.log_space), _coords=None, _cov_z=None)
