"""Robustness summary of a sweep: worst cases, the fraction meeting the spec, the
sensitivity of the tracking error to each parameter, and where the computed bounds hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._repr import short_repr
from .spec import SweepSpec

__all__ = ["RobustnessSummary", "summarize", "spearman", "read_summary"]


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman rank correlation of ``x`` and ``y``: Pearson's r of their average ranks
    (:func:`scipy.stats.rankdata`, ties get the mean of their ranks).

    It equals :func:`scipy.stats.spearmanr` up to rounding (1e-15 relative); the moments
    are taken in this order (population moments of the ranks) so that the summaries of
    earlier sweeps stay bit for bit the same.

    Parameters
    ----------
    x, y : ndarray
        Paired samples; pairs with a non-finite member are dropped.

    Returns
    -------
    float
        In [-1, 1]; NaN when either is constant or fewer than 3 finite pairs remain.
    """
    from scipy.stats import rankdata

    m = np.isfinite(x) & np.isfinite(y)
    if m.sum() < 3:
        return math.nan
    rx, ry = rankdata(x[m]), rankdata(y[m])
    sx, sy = rx.std(), ry.std()
    if not (sx > 0 and sy > 0):
        return math.nan
    return float(np.mean((rx - rx.mean()) * (ry - ry.mean())) / (sx * sy))


def _frac(mask: np.ndarray, of: np.ndarray | None = None) -> float:
    if of is None:
        return float(mask.mean()) if mask.size else math.nan
    n = int(of.sum())
    return float((mask & of).sum() / n) if n else math.nan


@short_repr("name", "n_runs", "n_diverged", "target", "fraction_meeting_spec", "fraction_bound_held")
@dataclass(frozen=True)
class RobustnessSummary:
    """What a sweep says about robustness.

    Attributes
    ----------
    name : str
        Sweep name.
    n_runs, n_diverged : int
    target : str
        The figure ranked (e.g. ``max_e_last``, rad).
    e_max, rms_e_max : float
        The tracking spec, rad (NaN: not set).
    fraction_meeting_spec : float
        Runs that did not diverge and met the spec.
    fraction_bound_held : float
        Runs whose simulated ``sup |r|`` after learning stayed inside the computed
        ``r_bound`` (of those where the bound is computable).
    fraction_realised_bound_held : float
        Same against the a-posteriori bound ``eps_realised / (K_v + B)`` up to
        ``realised_rtol`` (a self-check of the simulator and the bound formula: should be 1).
    realised_ratio_quantiles : dict
        ``min, median, max`` of ``sup |r| / (eps_realised / (K_v + B))`` (about 1: the bound
        is tight; the scatter is the sampling of the log).
    fraction_design_meets_spec : float
        Runs whose computed ``e_bound`` meets ``e_max``.
    region : dict
        Counts of runs by (design says the spec is met) x (simulation stayed inside the
        computed bound) and x (simulation met the spec):
        ``{"design_ok": {"inside_bound": n, "outside_bound": n, "meets_spec": n,
        "misses_spec": n}, "design_not_ok": {...}}``.
    target_quantiles : dict
        ``min, p05, median, p95, max`` of the target over the runs that did not diverge.
    sensitivity : list of dict
        ``{"parameter", "spearman", "abs"}`` per swept key, by decreasing ``|rho|``
        (rank correlation of the target with the parameter over the non-diverged runs).
    worst : list of dict
        The worst runs (diverged first, then by decreasing target): run index, parameters,
        target, ``max_e_last``, ``rms_e_last``, ``sup_r_last``, ``r_bound``, status.
    heatmap : dict or None
        Over two swept keys: ``x, y`` (keys), ``x_edges, y_edges`` (bin edges),
        ``count``, ``fraction_bound_held``, ``fraction_meets_spec``,
        ``fraction_design_meets_spec``, ``median_target`` (lists of rows, ``[y][x]``).
    parameters : list of str
        The swept keys.
    """

    name: str
    n_runs: int
    n_diverged: int
    target: str
    e_max: float
    rms_e_max: float
    fraction_meeting_spec: float
    fraction_bound_held: float
    fraction_realised_bound_held: float
    fraction_design_meets_spec: float
    realised_ratio_quantiles: dict[str, float]
    region: dict[str, dict[str, int]]
    target_quantiles: dict[str, float]
    sensitivity: list[dict[str, Any]]
    worst: list[dict[str, Any]]
    heatmap: dict[str, Any] | None
    parameters: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (NaN stays NaN here; the CLI writes it as null)."""
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RobustnessSummary:
        """Inverse of :meth:`to_dict` after a JSON round trip (null becomes NaN).

        Parameters
        ----------
        d : dict
            The ``summary.json`` content.

        Returns
        -------
        RobustnessSummary
        """
        def nan(v: Any) -> Any:
            if v is None:
                return math.nan
            if isinstance(v, dict):
                return {k: nan(x) for k, x in v.items()}
            if isinstance(v, list):
                return [nan(x) for x in v]
            return v

        names = set(cls.__dataclass_fields__)
        unknown = set(d) - names
        if unknown:
            from ..errors import ConfigError

            raise ConfigError(f"robustness summary: unknown key(s) {sorted(unknown)}")
        kw: dict[str, Any] = {k: (None if k == "heatmap" and v is None else nan(v)) for k, v in d.items()}
        return cls(**kw)

    def sensitivity_frame(self) -> Any:
        """The sensitivity table as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.sensitivity)

    def text(self) -> str:
        """A few lines for the terminal."""
        lines = [f"sweep {self.name}: {self.n_runs} runs, {self.n_diverged} diverged"]
        spec = []
        if math.isfinite(self.e_max):
            spec.append(f"max|e| after learning <= {self.e_max:g} rad")
        if math.isfinite(self.rms_e_max):
            spec.append(f"RMS e after learning <= {self.rms_e_max:g} rad")
        lines.append(f"  meeting the spec ({', '.join(spec) or 'no divergence'}): "
                     f"{100 * self.fraction_meeting_spec:.1f} %")
        lines.append(f"  inside the computed bound on |r|: {100 * self.fraction_bound_held:.1f} %; "
                     f"inside the realised bound: {100 * self.fraction_realised_bound_held:.1f} % (ratio "
                     f"{self.realised_ratio_quantiles['min']:.3f}..{self.realised_ratio_quantiles['max']:.3f}); "
                     f"design bound meets e_max: {100 * self.fraction_design_meets_spec:.1f} %")
        q = self.target_quantiles
        lines.append(f"  {self.target}: median {q['median']:.4g}, p95 {q['p95']:.4g}, max {q['max']:.4g}")
        if self.sensitivity:
            lines.append("  sensitivity (Spearman rho of " + self.target + "): " + ", ".join(
                f"{s['parameter']} {s['spearman']:+.2f}" for s in self.sensitivity))
        if self.worst:
            w = self.worst[0]
            params = ", ".join(f"{k} = {w[k]:.4g}" for k in self.parameters)
            lines.append(f"  worst run {w['run']}: {self.target} = {w['target']:.4g} ({w['status']}; {params})")
        return "\n".join(lines)


def _heatmap(runs: Any, spec: SweepSpec, keys: tuple[str, ...]) -> dict[str, Any] | None:
    if len(keys) != 2:
        return None
    kx, ky = keys
    out: dict[str, Any] = {"x": kx, "y": ky}
    idx = []
    for k in (kx, ky):
        v = runs[k].to_numpy(dtype=float)
        grid = next((p for p in spec.grid if p.key == k), None)
        if grid is not None and len(set(grid.values)) <= spec.bins:
            centers = np.array(sorted(set(grid.values)))
            if grid.relative:
                centers = centers * spec._base[grid.key]
            mids = (centers[1:] + centers[:-1]) / 2
            step = centers[-1] - centers[0] if centers.size > 1 else 1.0
            edges = np.concatenate([[centers[0] - step / max(2 * (centers.size - 1), 2)], mids,
                                    [centers[-1] + step / max(2 * (centers.size - 1), 2)]])
        else:
            lo, hi = float(np.nanmin(v)), float(np.nanmax(v))
            if not hi > lo:
                hi = lo + 1.0
            edges = np.linspace(lo, hi, spec.bins + 1)
        i = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, edges.size - 2)
        idx.append(i)
        out[f"{'x' if k == kx else 'y'}_edges"] = edges.tolist()
    nx, ny = len(out["x_edges"]) - 1, len(out["y_edges"]) - 1
    cell = idx[1] * nx + idx[0]
    count = np.bincount(cell, minlength=nx * ny)
    tgt = runs[spec.target].to_numpy(dtype=float)

    def frac(col: str) -> list[list[float]]:
        s = np.bincount(cell, weights=runs[col].to_numpy(dtype=float), minlength=nx * ny)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, s / np.maximum(count, 1), np.nan).reshape(ny, nx).tolist()

    med = np.full(nx * ny, np.nan)
    for c in np.unique(cell):
        vals = tgt[(cell == c) & np.isfinite(tgt)]
        if vals.size:
            med[c] = float(np.median(vals))
    out.update(count=count.reshape(ny, nx).tolist(), fraction_bound_held=frac("bound_held"),
               fraction_meets_spec=frac("meets_spec"),
               fraction_design_meets_spec=frac("design_meets_spec"),
               median_target=med.reshape(ny, nx).tolist())
    return out


def _q3(v: np.ndarray) -> dict[str, float]:
    v = v[np.isfinite(v)]
    if not v.size:
        return {"min": math.nan, "median": math.nan, "max": math.nan}
    return {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max())}


def summarize(runs: Any, spec: SweepSpec) -> RobustnessSummary:
    """Summarise a sweep's runs table.

    Parameters
    ----------
    runs : pandas.DataFrame
        The table of :func:`~fsnn_toolbox.sweep.run_sweep` (one row per run).
    spec : SweepSpec

    Returns
    -------
    RobustnessSummary
    """
    div = runs["diverged"].to_numpy(dtype=bool)
    ok = ~div
    tgt = runs[spec.target].to_numpy(dtype=float)
    good = ok & np.isfinite(tgt)
    rb = runs["r_bound"].to_numpy(dtype=float)
    held = runs["bound_held"].to_numpy(dtype=bool)
    design = runs["design_meets_spec"].to_numpy(dtype=bool)
    meets = runs["meets_spec"].to_numpy(dtype=bool)
    region = {}
    for name, m in (("design_ok", design), ("design_not_ok", ~design)):
        region[name] = {"inside_bound": int((m & held).sum()), "outside_bound": int((m & ~held).sum()),
                        "meets_spec": int((m & meets).sum()), "misses_spec": int((m & ~meets).sum())}
    if good.any():
        tv = tgt[good]
        quant = {"min": float(tv.min()), "p05": float(np.quantile(tv, 0.05)),
                 "median": float(np.median(tv)), "p95": float(np.quantile(tv, 0.95)),
                 "max": float(tv.max())}
    else:
        quant = dict.fromkeys(("min", "p05", "median", "p95", "max"), math.nan)
    keys = [p.key for p in spec.parameters]
    sens: list[dict[str, Any]] = []
    for k in keys:
        rho = spearman(runs[k].to_numpy(dtype=float)[good], tgt[good])
        sens.append({"parameter": k, "spearman": rho, "abs": abs(rho) if math.isfinite(rho) else -1.0})
    sens.sort(key=lambda s: -s["abs"])
    for s in sens:
        if s["abs"] < 0:
            s["abs"] = math.nan
    order = np.lexsort((runs["run"].to_numpy(), -np.nan_to_num(tgt, nan=np.inf), ~div))
    worst = []
    for j in order[: spec.worst]:
        row = runs.iloc[int(j)]
        d: dict[str, Any] = {"run": int(row["run"])}
        d.update({k: float(row[k]) for k in keys})
        d.update(target=float(row[spec.target]), max_e_last=float(row["max_e_last"]),
                 rms_e_last=float(row["rms_e_last"]), sup_r_last=float(row["sup_r_last"]),
                 r_bound=float(row["r_bound"]), status=str(row["status"]))
        worst.append(d)
    hm_keys = spec.heatmap or tuple(keys[:2])
    return RobustnessSummary(
        name=spec.name, n_runs=int(len(runs)), n_diverged=int(div.sum()), target=spec.target,
        e_max=spec.e_max, rms_e_max=spec.rms_e_max,
        fraction_meeting_spec=_frac(meets),
        fraction_bound_held=_frac(held, np.isfinite(rb)),
        fraction_realised_bound_held=_frac(runs["realised_bound_held"].to_numpy(dtype=bool), ok),
        fraction_design_meets_spec=_frac(design),
        realised_ratio_quantiles=_q3(runs["realised_ratio"].to_numpy(dtype=float)[ok]),
        region=region, target_quantiles=quant, sensitivity=sens, worst=worst,
        heatmap=_heatmap(runs, spec, hm_keys) if len(runs) else None, parameters=keys,
    )


def read_summary(folder: Any) -> RobustnessSummary:
    """The :class:`RobustnessSummary` of a finished sweep folder (``OUT/<name>/summary.json``).

    Parameters
    ----------
    folder : path-like
        The sweep's folder.

    Returns
    -------
    RobustnessSummary

    Raises
    ------
    ConfigError
        When the folder holds no readable summary.
    """
    import json
    from pathlib import Path

    from ..errors import ConfigError

    p = Path(folder) / "summary.json"
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such file (not a finished sweep folder)") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: not a JSON summary ({exc})") from None
    if not isinstance(d, dict):
        raise ConfigError(f"{p}: not a JSON summary")
    try:
        return RobustnessSummary.from_dict(d)
    except TypeError as exc:
        raise ConfigError(f"{p}: {exc}") from None
