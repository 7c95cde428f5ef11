"""The rules the analysis needs beyond each value's validity live in the design stage
(:meth:`LoopDescription.check_analysable`); ``fsnn check-gains`` calls them."""

from __future__ import annotations

import pytest

from fsnn_toolbox.design.loop import LoopDescription
from fsnn_toolbox.errors import ConfigError

PAPER = {"inertia": 0.003164, "kv": 2.0, "lam": 15.0, "eps_bound": 1.0}


def test_the_papers_loop_is_analysable() -> None:
    LoopDescription(**PAPER).check_analysable()
    LoopDescription(**PAPER, law="sigma", sigma=0.1, w_bound=5.0).check_analysable()
    LoopDescription(**PAPER, law="projection", w_max=5.0).check_analysable()


@pytest.mark.parametrize(("changes", "match"), [
    ({"kv": 2e12}, "kv = 2000000000000.0 is outside"),
    ({"eps_bound": 1e-12}, "eps_bound = 1e-12 is outside"),
    ({"inertia": 1e-9, "kv": 1e8, "lam": 1e-6}, "poles .* times apart"),
    ({"law": "sigma", "sigma": 0.1}, "needs w_bound"),
    ({"law": "projection"}, "needs w_max > 0"),
])
def test_each_rule_says_no(changes: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        LoopDescription(**{**PAPER, **changes}).check_analysable()


def test_a_model_may_give_the_weight_bound_and_the_cli_names_its_options() -> None:
    LoopDescription(**PAPER, law="sigma", sigma=0.1).check_analysable(weight_bound_from_model=True)
    with pytest.raises(ConfigError, match="--law sigma needs --w-max"):
        LoopDescription(**PAPER, law="sigma", sigma=0.1).check_analysable(
            lambda f: "--w-max" if f == "w_bound" else "--" + f)
