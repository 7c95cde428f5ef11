"""Fuzzing the loaders (CSV logs, model JSON, scenario TOML) with hypothesis.

Each loader either returns a valid object or raises the toolbox's documented input error
(a ValueError subclass with a one-line message); never another exception, a hang or a
NaN result.  Bounded by max_examples so it fits CI's time.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fsnn_toolbox.cli import main
from fsnn_toolbox.data import load_log
from fsnn_toolbox.errors import FSNNInputError
from fsnn_toolbox.model import FSNNRegressor, save_model
from fsnn_toolbox.model.modelfile import load_model

FUZZ = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**6), 10**6).map(str),
    st.sampled_from(["", " ", "nan", "NA", "x", "1e999", "-", "1,2", '"3"', "\t4"]),
)
row = st.lists(cell, min_size=1, max_size=5).map(",".join)
csv_text = st.builds(
    lambda header, rows, crlf: ("\r\n" if crlf else "\n").join([header, *rows]),
    st.lists(st.sampled_from(["t", "q", "tau", "v", " t", "q ", ""]), min_size=1, max_size=5).map(",".join),
    st.lists(row, max_size=12),
    st.booleans(),
)


@FUZZ
@given(text=csv_text)
@pytest.mark.slow
def test_fuzz_csv_loader(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("csv") / "log.csv"
    p.write_text(text)
    try:
        ds = load_log(p, columns=["tau"], time="t")
    except FSNNInputError as exc:
        msg = str(exc)
        assert "\n" not in msg and "log.csv" in msg
        return
    x = ds.column("tau")
    assert np.all(np.isfinite(x)) and len(ds) >= 3


@FUZZ
@given(data=st.binary(max_size=400))
@pytest.mark.slow
def test_fuzz_csv_bytes_through_cli(tmp_path_factory, capsys, data):
    d = tmp_path_factory.mktemp("bin")
    p = d / "log.csv"
    p.write_bytes(data)
    code = main(
        ["fit", str(p), "--target", "tau", "--input", "q", "--harmonics", "1", "-o", str(d / "m.json")]
    )
    err = capsys.readouterr().err
    assert code in (0, 2)
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
        assert not (d / "m.json").exists()


@pytest.fixture(scope="module")
def model_doc(tmp_path_factory):
    rng = np.random.default_rng(0)
    X = np.c_[rng.uniform(-1, 1, 400), rng.normal(size=400)]
    y = np.sign(X[:, 0]) + X[:, 1]
    m = FSNNRegressor(2, n_linear=1, jump=[0]).fit(X, y)
    p = tmp_path_factory.mktemp("m") / "m.json"
    save_model(m, p)
    return json.loads(p.read_text())


json_value = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-5, 5),
        st.floats(allow_nan=False, allow_infinity=False),
        st.text(max_size=5),
    ),
    lambda children: st.one_of(
        st.lists(children, max_size=3), st.dictionaries(st.text(max_size=4), children, max_size=3)
    ),
    max_leaves=6,
)


@FUZZ
@given(
    key=st.sampled_from(
        [
            "schema_version",
            "kind",
            "basis",
            "weights",
            "linear_coefficients",
            "inputs",
            "linear",
            "estimator",
            "fit",
            "content_sha256",
        ]
    ),
    value=json_value,
    rehash=st.booleans(),
)
@pytest.mark.slow
def test_fuzz_model_file(tmp_path_factory, model_doc, key, value, rehash):
    from fsnn_toolbox.model.modelfile import _digest

    doc = json.loads(json.dumps(model_doc))
    doc[key] = value
    if rehash and key != "content_sha256":
        doc["content_sha256"] = _digest(doc)
    p = tmp_path_factory.mktemp("mf") / "m.json"
    p.write_text(json.dumps(doc))
    try:
        saved = load_model(p)
    except FSNNInputError as exc:
        assert "\n" not in str(exc)
        return
    pred = saved.predict(np.array([[0.3, 1.0]]))
    assert np.all(np.isfinite(pred))


toml_scalar = st.one_of(
    st.integers(-3, 10**6), st.floats(-1e3, 1e3, allow_nan=False), st.booleans(), st.text(max_size=6)
)


@FUZZ
@given(
    section=st.sampled_from(
        ["plant", "friction", "reference", "controller", "law", "time", "logging", "bogus"]
    ),
    key=st.sampled_from(
        [
            "inertia",
            "damping",
            "model",
            "fc",
            "kind",
            "kv",
            "lam",
            "dt",
            "duration",
            "n_harmonics",
            "inputs",
            "amplitude",
            "x",
        ]
    ),
    value=toml_scalar,
)
def test_fuzz_scenario_toml(section, key, value):
    from fsnn_toolbox.sim import builtin_scenarios, scenario_from_dict

    base = tomllib.loads(builtin_scenarios()["paper_n2"].read_text())
    tbl = base.setdefault(section, {})
    if isinstance(tbl, dict):
        tbl[key] = value
    else:
        base[section] = value
    try:
        sc = scenario_from_dict(base, source="fuzz.toml")
    except FSNNInputError as exc:
        assert "\n" not in str(exc) and "fuzz.toml" in str(exc)
        return
    assert sc is not None
    _ = math


# ---- issue 15: nesting depth, carriage returns, model-file types

@FUZZ
@given(depth=st.integers(1, 5000), kind=st.sampled_from(["list", "dict"]), where=st.sampled_from(
    ["json", "scenario", "sweep", "recipe"]))
@pytest.mark.slow
def test_fuzz_nesting_depth(tmp_path_factory, capsys, depth, kind, where):
    d = tmp_path_factory.mktemp("deep")
    if where == "json":
        text = ("[" * depth + "]" * depth) if kind == "list" else ('{"a":' * depth + "1" + "}" * depth)
        p = d / "m.json"
        p.write_text(text)
        argv = ["predict", str(p), str(p)]
    else:
        value = ("[" * depth + "]" * depth) if kind == "list" else ("{a=" * depth + "1" + "}" * depth)
        p = d / "x.toml"
        p.write_text(f"x = {value}\n")
        argv = {"scenario": ["simulate", str(p)], "sweep": ["sweep", str(p), "--out", str(d / "o")],
                "recipe": ["report", str(p), "--out", str(d / "o")]}[where]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    if depth > 64:
        assert "nested more than 64 levels" in err


@FUZZ
@given(rows=st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=4, max_size=12),
       crs=st.lists(st.tuples(st.integers(0, 10_000), st.sampled_from(["\r", "\r\n", "\r\r"])), max_size=3),
       ending=st.sampled_from(["\n", "\r\n"]))
def test_fuzz_carriage_returns(tmp_path_factory, rows, crs, ending):
    from fsnn_toolbox.errors import DatasetError

    lines = ["t,q,tau"] + [f"{k * 0.01:.2f},{a!r},{b!r}" for k, (a, b) in enumerate(rows)]
    text = ending.join(lines) + ending
    for pos, ins in crs:
        pos %= len(text) + 1
        text = text[:pos] + ins + text[pos:]
    p = tmp_path_factory.mktemp("cr") / "log.csv"
    p.write_bytes(text.encode())
    stray = [i for i, c in enumerate(text) if c == "\r" and text[i + 1: i + 2] != "\n"]
    import warnings

    from fsnn_toolbox.data import TruncatedRowWarning

    try:
        with warnings.catch_warnings(record=True) as caught:
            # a CR LF inserted inside the last row cuts it short: read up to it, with one
            # warning naming the line (data.rows: the short-last-row rule)
            warnings.simplefilter("always", TruncatedRowWarning)
            ds = load_log(p, columns=["tau", "q"], time="t")
        for w in caught:
            assert issubclass(w.category, TruncatedRowWarning) and "log.csv: line" in str(w.message)
    except DatasetError as exc:
        msg = str(exc)
        assert "\n" not in msg and "log.csv" in msg
        if "carriage return" in msg:
            # the message names the line of the first stray CR (the file's bytes are scanned
            # before any row is parsed, so no other problem is reported instead)
            assert stray
            line = text[: stray[0]].count("\n") + 1
            assert f"line {line} " in msg, (msg, line)
        elif stray:
            pytest.fail(f"a stray CR was reported as something else: {msg}")
        return
    assert not stray  # a file with a stray CR is never loaded
    assert np.all(np.isfinite(ds.column("tau")))


_TYPE_VALUES = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=False, allow_infinity=False),
                         st.text(max_size=3), st.just([]), st.just({}), st.just([1.5]), st.just(["x"]))


def _paths(doc, prefix=()):
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            if k != "content_sha256":
                out.append((*prefix, k))
                out.extend(_paths(v, (*prefix, k)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:3]):
            out.append((*prefix, i))
            out.extend(_paths(v, (*prefix, i)))
    return out


@FUZZ
@given(data=st.data())
def test_fuzz_model_file_types_with_recomputed_hash(tmp_path_factory, model_doc, data):
    # any key of a real model file, set to a value of any JSON type, hash recomputed: the
    # loader refuses it with one line naming a key, or the model it returns predicts finite numbers
    from fsnn_toolbox.model.modelfile import _digest

    doc = json.loads(json.dumps(model_doc))
    path = data.draw(st.sampled_from(_paths(doc)))
    value = data.draw(_TYPE_VALUES)
    x = doc
    for k in path[:-1]:
        x = x[k]
    x[path[-1]] = value
    doc["content_sha256"] = _digest(doc)
    p = tmp_path_factory.mktemp("mt") / "m.json"
    p.write_text(json.dumps(doc))
    try:
        saved = load_model(p)
    except FSNNInputError as exc:
        assert "\n" not in str(exc) and "m.json" in str(exc)
        return
    pred = saved.predict(np.array([[0.3, 1.0]]))
    assert np.all(np.isfinite(pred))
