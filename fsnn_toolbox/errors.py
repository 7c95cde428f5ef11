"""Exception and warning types of the toolbox.

Every exception subclasses a built-in so that callers who do not know the
toolbox can still catch it (``except ValueError``).  The CLI maps
:class:`FSNNInputError` subclasses to exit status 2 and
:class:`DesignCheckFailed` to exit status 3.
"""

from __future__ import annotations

__all__ = [
    "FSNNInputError",
    "DatasetError",
    "ModelFileError",
    "ConfigError",
    "ParameterError",
    "ResourceLimitError",
    "OutputError",
    "NotFittedError",  # noqa: F822 (scikit-learn's class, by module __getattr__)
    "DivergenceError",
    "SimulationError",
    "DesignCheckFailed",
    "MissingExtraError",
    "FSNNWarning",
    "IllConditionedWarning",
    "ScenarioMismatchWarning",
]


class FSNNInputError(ValueError):
    """Bad input from a user: a file, a column, a key or a parameter.

    The message is one line that names the offending item.
    """


class DatasetError(FSNNInputError):
    """A CSV log that cannot be used (names the file, column and line)."""


class ModelFileError(FSNNInputError):
    """A model file that is malformed, of an unknown version or tampered with."""


class ConfigError(FSNNInputError):
    """A scenario, sweep or recipe TOML with a bad key or value (names the key)."""


class ParameterError(FSNNInputError):
    """A bad parameter value passed to a function or estimator."""


class ResourceLimitError(FSNNInputError):
    """A request that would exceed a resource limit (memory, steps), refused up front."""


class OutputError(FSNNInputError, OSError):
    """An output that cannot be written (no space, read-only, under a file) or that would
    destroy something (an input of the same command, a device); names the path.

    Also an :class:`OSError`, so code that caught the file system's error still does."""


class DivergenceError(ArithmeticError):
    """An iteration (delta rule, adaptation law, simulation) diverged.

    Raised instead of returning non-finite weights; the message names where.
    """


class SimulationError(RuntimeError):
    """A simulation stopped because a state became non-finite or blew up."""


class DesignCheckFailed(AssertionError):
    """A design check ran and did not pass (CLI exit status 3)."""


class MissingExtraError(ImportError):
    """An optional dependency is missing; the message gives the pip command."""


class FSNNWarning(UserWarning):
    """Base class of the toolbox's warnings."""


class IllConditionedWarning(FSNNWarning):
    """A least-squares problem was ill-conditioned and was regularised."""


class ScenarioMismatchWarning(FSNNWarning):
    """A design value typed in a recipe's ``[checks]`` or a sweep's ``[bounds]`` disagrees
    with the scenario that is simulated (the check then describes another loop)."""


def param_error(owner: str, name: str, expected: str, got: object) -> ParameterError:
    """Build the one message template for bad parameters.

    >>> str(param_error("FSNNRegressor", "n_harmonics", "an int in [1, inf)", 0))
    "The 'n_harmonics' parameter of FSNNRegressor must be an int in [1, inf). Got 0 instead."
    """
    return ParameterError(f"The {name!r} parameter of {owner} must be {expected}. Got {got!r} instead.")


def __getattr__(name: str) -> type:
    # scikit-learn's own class (a ValueError and an AttributeError), imported on first use so
    # that the CLI's error mapping does not load scikit-learn
    if name == "NotFittedError":
        from sklearn.exceptions import NotFittedError

        return NotFittedError
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
