"""``Scenario.with_overrides`` (a sweep run's scenario) against re-parsing the whole
overridden scenario, as it did before: ratios measured in the same run.

The re-parse builds every part again from the scenario's dict, re-reading the log files of
``kind = "log"`` signals and the model files of ``plant.model`` / ``controller.initial_model``;
``with_overrides`` validates and rebuilds only the tables the overrides touch.

Run: ``python benchmarks/bench_overrides.py``
"""

from __future__ import annotations

import copy
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OVERRIDES = {"controller.kv": 3.0, "controller.lam": 12.0, "law.learning_rate_fraction": 0.2,
             "plant.inertia": 0.0035}


def _reparse(sc, ov):
    from fsnn_toolbox.sim import scenario_from_dict

    d = copy.deepcopy(sc.to_dict())
    for key, value in ov.items():
        table, k = key.split(".")
        d[table][k] = value
    return scenario_from_dict(d, source=f"{sc.name} (overridden)")


def _per_call(fn, n):
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main() -> None:
    from fsnn_toolbox.sim import load_scenario

    print(f"{'scenario':34s} {'re-parse':>10s} {'with_overrides':>15s} {'ratio':>7s}")
    for name in ("paper_n2", "paper_n5", "reports/scenarios/brake_wheel_fsnn.toml",
                 "reports/scenarios/brake_wheel_replay_fsnn.toml"):
        sc = load_scenario(ROOT / name if name.endswith(".toml") else name)
        ov = {k: v for k, v in OVERRIDES.items() if not (k.startswith("plant.") and sc.plant.model is not None)}
        assert sc.with_overrides(ov).to_dict() == _reparse(sc, ov).to_dict()
        n = 200
        old = _per_call(lambda: _reparse(sc, ov), n)
        new = _per_call(lambda: sc.with_overrides(ov), n)
        print(f"{Path(name).stem:34s} {old * 1e6:8.0f} us {new * 1e6:13.0f} us {old / new:6.1f}x")


if __name__ == "__main__":
    main()
