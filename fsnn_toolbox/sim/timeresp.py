"""A simulation as python-control's ``TimeResponseData``, its plot and its text summary.

The signal names are those of ``fsnn simulate``'s CSV (:data:`SIGNAL_NAMES`), so
``res.to_timeresponse().to_pandas()`` has the CSV's columns.  The exogenous signals
(the reference ``q_d, q_d_dot`` and the ``disturbance``) are the response's inputs; every
other logged signal is an output; the adaptive weights ``W[i]`` are its states when they
were logged (``log_weights=True``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import MissingExtraError, ParameterError

__all__ = ["to_timeresponse", "plot_simulation", "simulation_summary", "INPUT_SIGNALS",
           "DEFAULT_PLOT_SIGNALS"]

#: logged signals that drive the loop (the response's inputs)
INPUT_SIGNALS = ("q_d", "q_d_dot", "disturbance")
#: what :meth:`SimulationResult.plot` shows by default
DEFAULT_PLOT_SIGNALS = ("q_d", "q", "e", "tau", "tau_fsnn", "friction")


def _control() -> Any:
    try:
        import control
    except ImportError:  # pragma: no cover
        raise MissingExtraError("python-control interop needs python-control: pip install control") from None
    return control


def to_timeresponse(res: Any, signals: Sequence[str] | None = None) -> Any:
    """The logged signals of a :class:`~fsnn_toolbox.sim.SimulationResult` as a
    ``control.TimeResponseData``.

    Parameters
    ----------
    res : SimulationResult
        The run.
    signals : sequence of str, optional
        Logged signals to include (default: all); those in :data:`INPUT_SIGNALS` become
        inputs, the others outputs.

    Returns
    -------
    control.TimeResponseData
        ``time`` in s; labels are the CSV's signal names; states ``W[i]`` when the weights
        were logged and ``signals`` is not given.

    Raises
    ------
    ParameterError
        An unknown signal name (the message lists the logged ones).
    """
    ct = _control()
    cols = list(res.columns)
    chosen = [c for c in cols if c != "t"] if signals is None else list(signals)
    bad = [s for s in chosen if s not in cols or s == "t"]
    if bad:
        raise ParameterError(f"to_timeresponse: no logged signal {bad[0]!r}; "
                             f"signals: {[c for c in cols if c != 't']}")
    ins = [s for s in chosen if s in INPUT_SIGNALS]
    outs = [s for s in chosen if s not in INPUT_SIGNALS]
    if not outs:
        raise ParameterError("to_timeresponse: choose at least one signal that is not an input "
                             f"({', '.join(INPUT_SIGNALS)})")
    t = np.asarray(res.t)

    def block(names: list[str]) -> np.ndarray:
        return np.asarray(res.signals[:, [cols.index(n) for n in names]]).T

    states = state_labels = None
    wh = res.weights_history
    if signals is None and wh is not None and wh.shape[0] == t.size and wh.shape[1]:
        states = np.asarray(wh).T
        state_labels = [f"W[{i}]" for i in range(wh.shape[1])]
    return ct.TimeResponseData(
        t, block(outs), states=states, inputs=block(ins) if ins else None,
        output_labels=outs, input_labels=ins or None, state_labels=state_labels,
        title=f"fsnn simulate: {res.name}", sysname=res.name, issiso=False,
        success=res.status == "ok", message=res.status,
    )


def plot_simulation(res: Any, signals: Sequence[str] = DEFAULT_PLOT_SIGNALS, **kwargs: Any) -> Any:
    """Plot chosen logged signals with python-control's ``time_response_plot``.

    Parameters
    ----------
    res : SimulationResult
        The run.
    signals : sequence of str
        Logged signals (default :data:`DEFAULT_PLOT_SIGNALS`).
    **kwargs
        Passed to ``control.TimeResponseData.plot``.

    Returns
    -------
    control.ControlPlot
    """
    return to_timeresponse(res, signals).plot(**kwargs)


def simulation_summary(res: Any) -> str:
    """What ``fsnn simulate`` prints: status, scheme, tracking errors, adaptation.

    Parameters
    ----------
    res : SimulationResult
        The run.

    Returns
    -------
    str
    """
    m = res.summary
    lines = [f"{res.name}: {res.status} ({res.scheme})"]
    if res.stopped_at is not None:
        lines.append(f"  stopped at t = {res.stopped_at:.6g} s")
    # milli-units of the position (a model plant's own unit; the wheel's rad otherwise)
    pu = (res.extra.get("units") or {}).get("position") or "rad"
    mu = {"rad": "mrad", "m": "mm"}.get(pu, f"1e-3 {pu}")
    lines.append(f"  rms e = {m['rms_e'] * 1e3:.3f} {mu}, first window {m['rms_e_first'] * 1e3:.3f} {mu}, "
                 f"last window {m['rms_e_last'] * 1e3:.3f} {mu}, max |e| = {m['max_abs_e'] * 1e3:.3f} {mu}")
    if res.learning is not None:
        lines.append(f"  adaptation gain F = {res.learning.adaptation_gain:.6g}; {res.learning.bound_used}")
        lines.append(f"  learning-rate mapping: {res.learning.mapping}")
        lines.append(f"  adaptive-part vs friction RMSE (last window) = {m['fsnn_friction_rmse_last']:.4g} N m")
    if m.get("weights_converged") is not None:
        cv = res.extra.get("convergence", {})
        def at(key: str) -> str:
            v = m.get(key)
            return "not settled" if v is None else f"{v:.4g} s"

        alone = f"the weights alone settle at {at('weights_settle_time_s')}, the error at {at('error_settle_time_s')}"
        by = m.get("convergence_decided_by") or ""
        lines.append("  weights: " + (f"converged at {m['settle_time_s']:.4g} s, decided by the {by} test "
                                      f"({alone})" if m["weights_converged"]
                                      else f"not converged ({cv.get('reason')}"
                                      + (f"; {alone})" if by else ")"))
                     + f"; criterion: {cv.get('criterion', {}).get('criterion', '')}")
    if "sampled_loop_factor" in res.extra:
        lines.append(f"  sampled loop factor (K_v + J lam + B) T / J = {res.extra['sampled_loop_factor']:.3g} "
                     "(stable below 2)")
    return "\n".join(lines)
