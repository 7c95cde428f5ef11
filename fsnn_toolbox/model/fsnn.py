"""The FSNN estimator: a scikit-learn style regressor on a Fourier basis."""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import NotFittedError

from ..errors import ParameterError, param_error
from .basis import FourierBasis
from .delta import run_delta_rule
from .lr import (
    DEFAULT_LEARNING_RATE_FRACTION,
    LearningRateBounds,
    learning_rate_bounds,
    sup_feature_norm_sq,
)
from .lstsq import CHUNK_ROWS, LstsqInfo, NormalEquations

__all__ = ["FSNNRegressor", "AUTO_MAX_NEURONS"]

_METHODS = ("lstsq", "delta")

#: ``n_harmonics="auto"`` uses 2 harmonics per input up to this many Fourier neurons, else 1
AUTO_MAX_NEURONS = 4096


def _check_xy(X: Any, y: Any | None, owner: str) -> tuple[np.ndarray, np.ndarray | None, list[str] | None]:
    names = None
    if hasattr(X, "columns"):
        names = [str(c) for c in X.columns]
    if hasattr(X, "toarray") or hasattr(X, "tocsr"):
        raise TypeError(f"{owner}: sparse input is not supported; pass a dense array (X.toarray())")
    Xa = np.asarray(X)
    if Xa.dtype.kind == "c" or (y is not None and np.asarray(y).dtype.kind == "c"):
        raise ParameterError(f"{owner}: Complex data not supported")
    Xa = Xa.astype(np.float64, copy=False)  # a TypeError on non-numbers propagates as is
    if Xa.ndim == 1:
        raise ParameterError(
            f"{owner}: expected a 2D array for X, got a 1D array. Reshape your data either "
            "using array.reshape(-1, 1) for one input or array.reshape(1, -1) for one sample"
        )
    if Xa.ndim != 2:
        raise ParameterError(f"{owner}: expected a 2D array for X, got {Xa.ndim} dimensions")
    if Xa.shape[0] == 0:
        raise ParameterError(
            f"{owner}: found array with 0 sample(s) (shape={Xa.shape}) while a minimum of 1 is required"
        )
    if Xa.shape[1] == 0:
        raise ParameterError(
            f"{owner}: found array with 0 feature(s) (shape={Xa.shape}) while a minimum of 1 is required."
        )
    if not np.all(np.isfinite(Xa)):
        raise ParameterError(f"{owner}: Input X contains NaN or infinity")
    ya = None
    if y is not None:
        ya = np.asarray(y, dtype=np.float64)
        if ya.ndim == 2 and ya.shape[1] == 1:
            from sklearn.utils.validation import column_or_1d

            ya = column_or_1d(ya, warn=True)  # sklearn's DataConversionWarning, then ravel
        if ya.ndim != 1:
            raise ParameterError(f"{owner}: y must be 1D, got shape {ya.shape}")
        if ya.shape[0] != Xa.shape[0]:
            raise ParameterError(
                f"{owner}: X and y have inconsistent numbers of samples: {Xa.shape[0]} and {ya.shape[0]}"
            )
        if not np.all(np.isfinite(ya)):
            raise ParameterError(f"{owner}: Input y contains NaN or infinity")
    return np.ascontiguousarray(Xa), ya, names


class FSNNRegressor(RegressorMixin, BaseEstimator):
    """Fourier Series Neural Network regressor (the paper's FSNN), with linear terms.

    A scikit-learn estimator (``BaseEstimator``, ``RegressorMixin``): it works in
    ``Pipeline``, ``GridSearchCV`` and the model-selection tools, raises scikit-learn's
    ``NotFittedError`` before ``fit``, and passes ``check_estimator`` with its default
    parameters.

    ``y ~ W^T phi(x_basis) + c^T x_linear``: the last ``n_linear`` columns of ``X``
    enter linearly (for example the acceleration, so that ``force = M a + FSNN(v)``
    recovers the mass ``M``); the others are the inputs of the Fourier basis.

    Parameters
    ----------
    n_harmonics : int, sequence of int or "auto", default "auto"
        Harmonics ``N_i`` per basis input. ``"auto"``: 2 per input while the network keeps
        at most :data:`AUTO_MAX_NEURONS` Fourier neurons (up to 6 inputs in the product
        form, 5 in the tensor form), else 1 per input (the neuron count grows as
        ``(2N)^m``); the value used is ``n_harmonics_``.
    form : {"product", "tensor"}, default "product"
        ``product`` is the paper's Figure 1 (``1 + prod(2 N_i)`` neurons), ``tensor``
        adds the lower-order terms (``prod(1 + 2 N_i)``).
    domain : sequence of (lo, hi), optional
        Domain of each basis input; by default the data's range widened by ``margin``.
        Inputs outside are clipped to it.
    margin : float, default 0.05
        Relative widening of a data-derived domain.
    base_frequency : float or sequence of float, optional
        ``w0`` in rad per input unit; by default the domain spans ``period_fraction``
        of a period.
    period_fraction : float, default 0.9
        See :meth:`FourierBasis.from_data`.
    jump : sequence of int or str, default ()
        Basis inputs (index or name) that get a jump neuron at zero, for the
        friction step at zero velocity that no continuous basis can fit.
    jump_kind : {"sign", "stribeck"}, default "sign"
        ``sign(x)``, or ``sign(x)`` and ``sign(x) exp(-(x/v_s)^2)`` (step plus Stribeck bump).
    stribeck_velocity : float, optional
        ``v_s`` (input units); by default fitted (least squares on the data).
    n_linear : int, default 0
        Number of trailing columns of ``X`` that enter linearly.
    method : {"lstsq", "delta"}, default "lstsq"
        Exact least squares (streamed normal equations) or the paper's delta rule.
    ridge : float, default 0.0
        Penalty ``ridge ||w||^2`` (least squares only).
    learning_rate : float, optional
        Absolute delta-rule ``eta``; overrides ``learning_rate_fraction``.
    learning_rate_fraction : float, default 0.25
        ``eta`` as a fraction of the maximum permissible (per-sample) learning rate
        ``2 / sup ||phi||^2`` — 0.25 as in the paper.
    epochs : int, default 100
        Maximum delta-rule epochs.
    shuffle : bool, default True
        Seeded reshuffle of the samples each epoch.
    random_state : int, default 0
        Seed of the shuffles.
    tol : float, default 1e-6
        Early stop of the delta rule on relative loss improvement.
    patience : int, default 3
        Epochs below ``tol`` before stopping.
    input_names : sequence of str, optional
        Names of the columns of ``X`` (taken from a DataFrame's columns by default).
    shape : ShapeSpec, dict or str, optional
        Shape constraints on the friction curve (one-input basis): dissipative, non-decreasing
        beyond a Stribeck velocity or a bounded negative slope, a minimum slope at the domain
        edges, odd symmetry, no bias neuron unless asked (see
        :class:`~fsnn_toolbox.model.shape.ShapeSpec`).  Least squares becomes a QP
        (:func:`~fsnn_toolbox.model.shape.solve_shaped_normal`); the delta rule is projected
        onto the same polyhedron after every epoch.
    smoothness : float, default 0.0
        Weight of the curvature penalty ``smoothness * n * mean((W^2 f'')^2)`` (least squares,
        one-input basis; see :func:`~fsnn_toolbox.model.shape.smoothness_penalty`): an
        alternative to cutting harmonics.

    Attributes
    ----------
    basis_ : FourierBasis
        The fitted basis.
    weights_ : ndarray
        Weights of the basis neurons, then of the linear terms.
    linear_coef_ : ndarray
        The linear terms' coefficients (``weights_[basis_.n_neurons:]``).
    n_harmonics_ : tuple of int
        Harmonics per basis input actually used.
    n_features_in_ : int
        Columns of ``X``.
    feature_names_in_ : ndarray of str
        Set when ``X`` had column names.
    lstsq_info_ : LstsqInfo or None
        Conditioning and solver of a least-squares fit.
    learning_rate_ : float or None
        The delta rule's ``eta``.
    lr_bounds_ : LearningRateBounds
        Bounds of the basis on the training data.
    loss_history_ : list of float
        Delta rule: mean ``e^2/2`` per epoch.
    n_iter_ : int
        Delta-rule epochs run (0 for least squares).
    jump_effect_ : dict or None
        Training RMSE and max error with and without the jump neurons.
    shape_info_ : ShapedInfo or None
        How the shaped (or smoothed) least squares was solved, which constraints are active.
    constraints_ : ShapeConstraints or None
        The shape's constraints on ``weights_`` (basis neurons, then free linear terms).

    Examples
    --------
    >>> import numpy as np
    >>> v = np.linspace(-1, 1, 401)[:, None]
    >>> y = 2.0 * np.sin(np.pi * v[:, 0] / 1.1)
    >>> m = FSNNRegressor(n_harmonics=3, domain=[(-1.1, 1.1)], period_fraction=0.5).fit(v, y)
    >>> bool(np.max(np.abs(m.predict(v) - y)) < 1e-9)
    True
    """

    basis_: FourierBasis
    weights_: np.ndarray
    lstsq_info_: LstsqInfo | None
    learning_rate_: float | None
    jump_effect_: dict[str, float] | None
    shape_info_: Any
    constraints_: Any
    loss_history_: list[float]
    n_iter_: int

    def __init__(
        self,
        n_harmonics: int | Sequence[int] | str = "auto",
        *,
        form: str = "product",
        domain: Sequence[tuple[float, float]] | None = None,
        margin: float = 0.05,
        base_frequency: float | Sequence[float] | None = None,
        period_fraction: float = 0.9,
        jump: Sequence[int | str] = (),
        jump_kind: str = "sign",
        stribeck_velocity: float | None = None,
        n_linear: int = 0,
        method: str = "lstsq",
        ridge: float = 0.0,
        learning_rate: float | None = None,
        learning_rate_fraction: float = DEFAULT_LEARNING_RATE_FRACTION,
        epochs: int = 100,
        shuffle: bool = True,
        random_state: int = 0,
        tol: float = 1e-6,
        patience: int = 3,
        input_names: Sequence[str] | None = None,
        shape: Any = None,
        smoothness: float = 0.0,
    ) -> None:
        self.n_harmonics = n_harmonics
        self.form = form
        self.domain = domain
        self.margin = margin
        self.base_frequency = base_frequency
        self.period_fraction = period_fraction
        self.jump = jump
        self.jump_kind = jump_kind
        self.stribeck_velocity = stribeck_velocity
        self.n_linear = n_linear
        self.method = method
        self.ridge = ridge
        self.learning_rate = learning_rate
        self.learning_rate_fraction = learning_rate_fraction
        self.epochs = epochs
        self.shuffle = shuffle
        self.random_state = random_state
        self.tol = tol
        self.patience = patience
        self.input_names = input_names
        self.shape = shape
        self.smoothness = smoothness

    # ------------------------------------------------------------ sklearn plumbing
    @classmethod
    def _param_names(cls) -> list[str]:
        """Parameter names in the signature's order."""
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """Parameters of this estimator (scikit-learn protocol), in the signature's order
        (the order they are written to a model file).

        Parameters
        ----------
        deep : bool
            Ignored (no nested estimators); kept for the protocol.

        Returns
        -------
        dict
        """
        return {k: getattr(self, k) for k in self._param_names()}

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        return tags

    def _harmonics(self, m: int) -> int | Sequence[int]:
        n = self.n_harmonics
        if isinstance(n, str):
            if n != "auto":
                raise param_error("FSNNRegressor", "n_harmonics", 'an int in [1, inf), a sequence of them or "auto"', n)
            per = 4 if self.form == "product" else 5
            return 2 if per**m <= AUTO_MAX_NEURONS else 1
        return n

    # ------------------------------------------------------------ validation
    def _validate_params(self) -> None:
        own = "FSNNRegressor"
        if self.form not in ("product", "tensor"):
            raise param_error(own, "form", "a str among {'product', 'tensor'}", self.form)
        if self.method not in _METHODS:
            raise param_error(own, "method", "a str among {'lstsq', 'delta'}", self.method)
        if self.jump_kind not in ("sign", "stribeck"):
            raise param_error(own, "jump_kind", "a str among {'sign', 'stribeck'}", self.jump_kind)
        if (
            not isinstance(self.n_linear, (int, np.integer))
            or isinstance(self.n_linear, bool)
            or self.n_linear < 0
        ):
            raise param_error(own, "n_linear", "an int in [0, inf)", self.n_linear)
        for name, lo in (("ridge", 0.0), ("margin", 0.0), ("tol", 0.0), ("smoothness", 0.0)):
            v = getattr(self, name)
            if (
                not isinstance(v, (int, float, np.floating, np.integer))
                or isinstance(v, bool)
                or not (v >= lo)
                or not math.isfinite(v)
            ):
                raise param_error(own, name, f"a float in [{lo:g}, inf)", v)
        f = self.learning_rate_fraction
        if (
            not isinstance(f, (int, float, np.floating))
            or isinstance(f, bool)
            or not (0 < f)
            or not math.isfinite(f)
        ):
            raise param_error(own, "learning_rate_fraction", "a float in (0, inf)", f)
        if self.learning_rate is not None and not (
            isinstance(self.learning_rate, (int, float, np.floating))
            and self.learning_rate > 0
            and math.isfinite(self.learning_rate)
        ):
            raise param_error(own, "learning_rate", "a float in (0, inf) or None", self.learning_rate)
        for name in ("epochs", "patience"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
                raise param_error(own, name, "an int in [1, inf)", v)
        if self.stribeck_velocity is not None and not (self.stribeck_velocity > 0):
            raise param_error(own, "stribeck_velocity", "a float in (0, inf) or None", self.stribeck_velocity)
        if self.smoothness and self.method != "lstsq":
            raise ParameterError("FSNNRegressor: smoothness is a least-squares penalty (method='lstsq')")
        if self.shape is not None:
            from .shape import ShapeSpec

            ShapeSpec.coerce(self.shape)

    def _shape_setup(self, basis: FourierBasis, n_lin: int) -> None:
        """The constraints (and smoothness penalty) of the fitted basis."""
        self.constraints_ = None
        self._penalty = None
        if self.shape is not None:
            from .shape import shape_constraints

            self.constraints_ = shape_constraints(basis, self.shape, n_linear=n_lin)
        if self.smoothness:
            from .shape import ShapeSpec, smoothness_penalty

            sp = ShapeSpec.coerce(self.shape)
            self._penalty = smoothness_penalty(basis, grid=sp.grid if sp else 401, n_linear=n_lin)

    def _solve(self, ne: NormalEquations) -> None:
        """Weights from the normal equations: plain least squares, or the shaped QP."""
        import warnings

        from ..errors import IllConditionedWarning

        if self.constraints_ is None and self._penalty is None:
            self.weights_, self.lstsq_info_ = ne.solve(self.ridge)
            return
        from .shape import solve_shaped_normal

        # the unconstrained solve only for its conditioning figures (reported as before)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            _, self.lstsq_info_ = ne.solve(self.ridge)
        pen = None if self._penalty is None else float(self.smoothness) * ne.n_samples * self._penalty
        self.weights_, self.shape_info_ = solve_shaped_normal(
            ne.full_gram(), ne.rhs, self.constraints_, ridge=float(self.ridge), penalty=pen,
            smoothness=float(self.smoothness))

    def _split(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = X.shape[1] - int(self.n_linear)
        if m < 1:
            raise ParameterError(
                f"FSNNRegressor: X has {X.shape[1]} column(s) but n_linear={self.n_linear} "
                "leaves none for the Fourier basis"
            )
        return np.ascontiguousarray(X[:, :m]), np.ascontiguousarray(X[:, m:])

    def _names(self, names: list[str] | None, n_cols: int) -> list[str]:
        if self.input_names is not None:
            got = [str(n) for n in self.input_names]
            if len(got) != n_cols:
                raise param_error("FSNNRegressor", "input_names", f"{n_cols} names", self.input_names)
            return got
        return names if names is not None else [f"x{i + 1}" for i in range(n_cols)]

    def _jump_indices(self, names: list[str], m: int) -> tuple[int, ...]:
        out = []
        for j in self.jump:
            if isinstance(j, str):
                if j not in names[:m]:
                    raise ParameterError(
                        f"FSNNRegressor: jump input {j!r} is not one of the basis inputs {names[:m]}"
                    )
                out.append(names.index(j))
            else:
                if not 0 <= int(j) < m:
                    raise param_error("FSNNRegressor", "jump", f"input indices in [0, {m})", self.jump)
                out.append(int(j))
        return tuple(out)

    def _make_basis(
        self, Xb: np.ndarray, names: list[str], jump: tuple[int, ...], vs: Sequence[float] = ()
    ) -> FourierBasis:
        return FourierBasis.from_data(
            Xb,
            self._harmonics(Xb.shape[1]),
            form=self.form,
            domain=self.domain,
            margin=self.margin,
            base_frequency=self.base_frequency,
            period_fraction=self.period_fraction,
            input_names=names[: Xb.shape[1]],
            jump=jump,
            jump_kind=self.jump_kind,
            stribeck_velocity=vs,
        )

    # ------------------------------------------------------------ features
    def _normal_equations(
        self, basis: FourierBasis, Xb: np.ndarray, L: np.ndarray, y: np.ndarray
    ) -> NormalEquations:
        basis.check_memory(min(len(y), CHUNK_ROWS), what="fit")
        ne = NormalEquations(basis.n_neurons + L.shape[1])
        ne.add_stream(lambda a, b, buf: basis.features(Xb[a:b], L[a:b], buf), y)
        return ne

    def _fit_stribeck_velocity(
        self, Xb: np.ndarray, L: np.ndarray, y: np.ndarray, names: list[str], jump: tuple[int, ...]
    ) -> tuple[float, ...]:
        from scipy.optimize import minimize_scalar

        base = self._make_basis(Xb, names, ())
        widths = [base.domain[j][1] - base.domain[j][0] for j in jump]
        scale = max(widths)

        def sse(logv: float) -> float:
            vs = tuple(math.exp(logv) * w / scale for w in widths)
            b = self._make_basis(Xb, names, jump, vs)
            ne = self._normal_equations(b, Xb, L, y)
            with np.errstate(all="ignore"):
                import warnings

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    w, _ = ne.solve(self.ridge)
            g = ne.full_gram()
            return float(ne.yy - 2 * w @ ne.rhs + w @ g @ w)

        res = minimize_scalar(
            sse, bounds=(math.log(scale * 1e-4), math.log(scale)), method="bounded", options={"xatol": 1e-3}
        )
        return tuple(math.exp(res.x) * w / scale for w in widths)

    # ------------------------------------------------------------ fitting
    def fit(self, X: Any, y: Any) -> FSNNRegressor:
        """Fit the network.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_inputs + n_linear)
            Basis inputs, then linear regressors.
        y : array_like, shape (n_samples,)
            Target.

        Returns
        -------
        FSNNRegressor
            ``self``.

        Raises
        ------
        ParameterError
            Bad parameters or data (non-finite values, shapes).
        DivergenceError
            The delta rule diverged (learning rate too high).
        """
        self._validate_params()
        if y is None:
            raise ParameterError("FSNNRegressor requires y to be passed, but the target y is None")
        Xa, ya, names = _check_xy(X, y, "FSNNRegressor.fit")
        assert ya is not None
        if Xa.shape[0] < 2:
            raise ParameterError(f"FSNNRegressor.fit needs at least 2 samples, got n_samples = {Xa.shape[0]}")
        self._reset()
        Xb, L = self._split(Xa)
        names = self._names(names, Xa.shape[1])
        jump = self._jump_indices(names, Xb.shape[1])
        vs: tuple[float, ...] = ()
        if jump and self.jump_kind == "stribeck":
            vs = (
                (float(self.stribeck_velocity),) * len(jump)
                if self.stribeck_velocity is not None
                else self._fit_stribeck_velocity(Xb, L, ya, names, jump)
            )
        basis = self._make_basis(Xb, names, jump, vs)
        self._set_shape(Xa, names, basis, L.shape[1])
        self._shape_setup(basis, L.shape[1])
        if self.method == "lstsq":
            ne = self._normal_equations(basis, Xb, L, ya)
            self._solve(ne)
            self._ne = ne
            if jump:
                self.jump_effect_ = self._jump_effect(ne, basis, Xb, L, ya)
        else:
            self.weights_ = np.zeros(basis.n_neurons + L.shape[1])
            self._run_delta(Xb, L, ya, self.epochs)
        gram = self._ne.full_gram() if self.method == "lstsq" else None
        self._lr_args: tuple[Any, Any, Any] = (Xb, L if L.shape[1] else None, gram)
        return self

    def _reset(self) -> None:
        for attr in (
            "basis_",
            "weights_",
            "_ne",
            "lstsq_info_",
            "learning_rate_",
            "jump_effect_",
            "_lr_bounds",
            "_lr_args",
            "feature_names_in_",
            "_penalty",
        ):
            if hasattr(self, attr):
                delattr(self, attr)
        self.loss_history_ = []
        self.n_iter_ = 0
        self.lstsq_info_ = None
        self.learning_rate_ = None
        self.jump_effect_ = None
        self.shape_info_ = None
        self.constraints_ = None
        self._penalty = None

    def _set_shape(self, Xa: np.ndarray, names: list[str], basis: FourierBasis, n_lin: int) -> None:
        self.basis_ = basis
        self.n_harmonics_ = tuple(basis.n_harmonics)
        self.n_features_in_ = Xa.shape[1]
        self._input_names = names
        self._n_lin = n_lin
        if self.input_names is None and not all(n == f"x{i + 1}" for i, n in enumerate(names)):
            self.feature_names_in_ = np.asarray(names, dtype=object)

    def _run_delta(self, Xb: np.ndarray, L: np.ndarray, y: np.ndarray, epochs: int) -> None:
        if self.learning_rate_ is None:
            if self.learning_rate is not None:
                self.learning_rate_ = float(self.learning_rate)
            else:
                sup = sup_feature_norm_sq(self.basis_, Xb, L if L.shape[1] else None)
                self.learning_rate_ = float(self.learning_rate_fraction) * 2.0 / sup
        rng = np.random.default_rng(self.random_state + self.n_iter_)
        res = run_delta_rule(
            self.basis_,
            Xb,
            L,
            y,
            self.weights_,
            self.learning_rate_,
            epochs=epochs,
            shuffle=bool(self.shuffle),
            rng=rng,
            tol=float(self.tol),
            patience=int(self.patience),
            project=self._projector(),
        )
        self.loss_history_.extend(res.loss_history)
        self.n_iter_ += res.n_epochs

    def _projector(self) -> Any:
        c = getattr(self, "constraints_", None)
        if c is None:
            return None
        from .shape import project_weights

        def project(w: np.ndarray) -> None:
            w[:] = project_weights(w, c)

        return project

    def _jump_effect(
        self, ne: NormalEquations, basis: FourierBasis, Xb: np.ndarray, L: np.ndarray, y: np.ndarray
    ) -> dict[str, float]:
        import warnings

        keep = np.r_[np.arange(basis.n_fourier), basis.n_neurons + np.arange(L.shape[1])]
        sub = NormalEquations(keep.size)
        sub.gram = np.asfortranarray(ne.full_gram()[np.ix_(keep, keep)])
        sub.rhs = ne.rhs[keep]
        sub.yy = ne.yy
        sub.n_samples = ne.n_samples
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w0, _ = sub.solve(self.ridge)
        nb = basis.n_fourier
        base = basis.with_jump(())
        pred_without = self._predict_with(base, w0[:nb], w0[nb:], Xb, L)
        pred_with = self._predict_with(
            basis, self.weights_[: basis.n_neurons], self.weights_[basis.n_neurons :], Xb, L
        )
        r0, r1 = y - pred_without, y - pred_with
        return {
            "rmse_without_jump": float(np.sqrt(np.mean(r0**2))),
            "rmse_with_jump": float(np.sqrt(np.mean(r1**2))),
            "max_abs_error_without_jump": float(np.max(np.abs(r0))),
            "max_abs_error_with_jump": float(np.max(np.abs(r1))),
        }

    def partial_fit(self, X: Any, y: Any) -> FSNNRegressor:
        """Update the fit with more data without forgetting what was seen.

        Least squares: the new rows are folded into the normal equations and the
        system is solved again (recursive least squares, exact).  Delta rule: one
        epoch over the new rows from the current weights.  The first call fixes the
        basis (its domain comes from that batch unless ``domain`` is given).

        Parameters
        ----------
        X : array_like, shape (n_samples, n_inputs + n_linear)
            New rows.
        y : array_like, shape (n_samples,)
            New targets.

        Returns
        -------
        FSNNRegressor
            ``self``.
        """
        Xa, ya, names = _check_xy(X, y, "FSNNRegressor.partial_fit")
        assert ya is not None
        if not hasattr(self, "basis_"):
            self._validate_params()
            self._reset()
            Xb, L = self._split(Xa)
            names = self._names(names, Xa.shape[1])
            jump = self._jump_indices(names, Xb.shape[1])
            vs = (
                (float(self.stribeck_velocity or 0.1 * (Xb.max() - Xb.min() or 1.0)),) * len(jump)
                if jump and self.jump_kind == "stribeck"
                else ()
            )
            basis = self._make_basis(Xb, names, jump, vs)
            self._set_shape(Xa, names, basis, L.shape[1])
            self._shape_setup(basis, L.shape[1])
            self.weights_ = np.zeros(basis.n_neurons + L.shape[1])
            if self.method == "lstsq":
                self._ne = NormalEquations(basis.n_neurons + L.shape[1])
        else:
            self._check_n_features(Xa)
            Xb, L = self._split(Xa)
        if self.method == "lstsq":
            self._ne.add_stream(lambda a, b, buf: self.basis_.features(Xb[a:b], L[a:b], buf), ya)
            self._solve(self._ne)
        else:
            self._run_delta(Xb, L, ya, 1)
        self.lr_bounds_ = (
            learning_rate_bounds(self.basis_) if L.shape[1] == 0 else learning_rate_bounds(self.basis_, Xb, L)
        )
        return self

    # ------------------------------------------------------------ prediction
    def _check_fitted(self) -> None:
        if not hasattr(self, "basis_"):
            raise NotFittedError(
                "This FSNNRegressor instance is not fitted yet. Call 'fit' with appropriate "
                "arguments before using this estimator."
            )

    def _check_n_features(self, Xa: np.ndarray) -> None:
        if Xa.shape[1] != self.n_features_in_:
            raise ParameterError(
                f"X has {Xa.shape[1]} features, but FSNNRegressor is expecting "
                f"{self.n_features_in_} features as input"
            )

    @staticmethod
    def _predict_with(
        basis: FourierBasis, w: np.ndarray, c: np.ndarray, Xb: np.ndarray, L: np.ndarray
    ) -> np.ndarray:
        n = Xb.shape[0]
        out = np.empty(n)
        buf = np.empty((min(n, CHUNK_ROWS), basis.n_neurons))
        for a in range(0, n, CHUNK_ROWS):
            b = min(n, a + CHUNK_ROWS)
            out[a:b] = basis.evaluate(Xb[a:b], out=buf[: b - a]) @ w
            if c.size:
                out[a:b] += L[a:b] @ c
        return out

    def predict(self, X: Any) -> np.ndarray:
        """Network output for ``X`` (in chunks; memory stays bounded).

        Parameters
        ----------
        X : array_like, shape (n_samples, n_inputs + n_linear)

        Returns
        -------
        ndarray, shape (n_samples,)
        """
        self._check_fitted()
        Xa, _, _ = _check_xy(X, None, "FSNNRegressor.predict")
        self._check_n_features(Xa)
        Xb, L = self._split(Xa)
        nb = self.basis_.n_neurons
        return self._predict_with(self.basis_, self.weights_[:nb], self.weights_[nb:], Xb, L)

    def predict_fsnn(self, X_basis: Any) -> np.ndarray:
        """Output of the Fourier part alone (no linear terms) for basis inputs ``X_basis``.

        Parameters
        ----------
        X_basis : array_like, shape (n_samples, n_inputs)

        Returns
        -------
        ndarray, shape (n_samples,)
        """
        self._check_fitted()
        Xb = np.asarray(X_basis, dtype=float)
        if Xb.ndim == 1:
            Xb = Xb[:, None]
        nb = self.basis_.n_neurons
        return self._predict_with(
            self.basis_, self.weights_[:nb], np.zeros(0), Xb, np.zeros((Xb.shape[0], 0))
        )

    def score(self, X: Any, y: Any) -> float:
        """Coefficient of determination R^2 of ``predict(X)`` against ``y``.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_inputs + n_linear)
            Inputs.
        y : array_like, shape (n_samples,)
            Target.

        Returns
        -------
        float
        """
        _, ya, _ = _check_xy(X, y, "FSNNRegressor.score")
        assert ya is not None
        res = ya - self.predict(X)
        dev = ya - ya.mean()
        sst = float(dev @ dev)
        return 1.0 - float(res @ res) / sst if sst > 0 else (1.0 if not np.any(res) else 0.0)

    # ------------------------------------------------------------ accessors
    @property
    def linear_coef_(self) -> np.ndarray:
        """Coefficients of the linear terms."""
        self._check_fitted()
        return self.weights_[self.basis_.n_neurons :]

    def get_feature_names_out(self, input_features: Sequence[str] | None = None) -> np.ndarray:
        """Names of the network's features, in the order of ``weights_``: the neurons
        (``1``, ``cos(1w*v)``, ``sin(1w*v)*cos(2w*q)``, ``sign(v)``...) then the linear terms.

        Parameters
        ----------
        input_features : sequence of str, optional
            Names of the columns of ``X``; by default those seen in ``fit``
            (``feature_names_in_``, or ``input_names``, or ``x1, x2, ...``).  When given,
            they must match ``feature_names_in_`` if that is set.

        Returns
        -------
        ndarray of str, shape (n_weights,)
        """
        self._check_fitted()
        names = list(self._input_names)
        if input_features is not None:
            got = [str(n) for n in input_features]
            if len(got) != self.n_features_in_:
                raise ValueError(f"input_features should have length equal to number of features "
                                 f"({self.n_features_in_}), got {len(got)}")
            if hasattr(self, "feature_names_in_") and got != list(self.feature_names_in_):
                raise ValueError("input_features is not equal to feature_names_in_")
            names = got
        m = self.basis_.n_inputs
        basis = self.basis_ if names[:m] == list(self.basis_.input_names) else \
            FourierBasis(self.basis_.n_harmonics, self.basis_.domain, self.basis_.base_frequency,
                         form=self.basis_.form, input_names=tuple(names[:m]), jump=self.basis_.jump,
                         jump_kind=self.basis_.jump_kind, stribeck_velocity=self.basis_.stribeck_velocity)
        return np.asarray(basis.feature_names() + names[m:], dtype=object)

    @property
    def input_names_(self) -> list[str]:
        """Names of the columns of ``X`` (basis inputs, then linear terms)."""
        self._check_fitted()
        return list(self._input_names)

    @property
    def lr_bounds_(self) -> LearningRateBounds:
        """Learning-rate bounds of the fitted basis on the training data (computed on first use)."""
        self._check_fitted()
        if getattr(self, "_lr_bounds", None) is None:
            X, L, gram = self._lr_args
            self._lr_bounds = (
                learning_rate_bounds(self.basis_, X, L, gram=gram)
                if X is not None
                else (learning_rate_bounds(self.basis_))
            )
            self._lr_args = (None, None, None)
        return self._lr_bounds

    @lr_bounds_.setter
    def lr_bounds_(self, value: LearningRateBounds) -> None:
        self._lr_bounds = value

    def learning_rate_bounds(self) -> LearningRateBounds:
        """The learning-rate bounds of the fitted basis on its training data."""
        self._check_fitted()
        return self.lr_bounds_
