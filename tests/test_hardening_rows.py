"""Issue 25 part 7: a log cut short in its last row is read up to it, with one warning."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from fsnn_toolbox.data import TruncatedRowWarning, complete_rows, field_counts, load_log
from fsnn_toolbox.errors import DatasetError


def _rows(n: int) -> bytes:
    return b"".join(f"{0.001 * k!r},{float(np.sin(0.01 * k))!r},{k % 7}\n".encode() for k in range(n))


def test_last_row_cut_short_is_dropped_with_one_warning_naming_file_and_line(tmp_path):
    p = tmp_path / "cut.csv"
    p.write_bytes(b"t_s,q_m,u_N\n" + _rows(50) + b"0.05,0.4")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        ds = load_log(p, columns=["q_m", "u_N"], time="t_s")
    assert len(ds) == 50
    ours = [x for x in w if issubclass(x.category, TruncatedRowWarning)]
    assert len(ours) == 1 and len(w) == 1
    msg = str(ours[0].message)
    assert str(p) in msg and "line 52 has 2 fields, expected 3" in msg


def test_last_row_cut_short_with_a_newline_and_blank_tail(tmp_path):
    p = tmp_path / "cut.csv"
    p.write_bytes(b"t_s,q_m,u_N\n" + _rows(50) + b"0.05,0.4\n\n\n")
    with pytest.warns(TruncatedRowWarning, match="line 52 has 2 fields"):
        ds = load_log(p, columns=["q_m"], time="t_s")
    assert len(ds) == 50


def test_short_row_that_is_not_the_last_is_an_error_naming_the_line(tmp_path):
    p = tmp_path / "bad.csv"
    body = _rows(50).split(b"\n")
    body[20] = b"0.02,0.1"
    p.write_bytes(b"t_s,q_m,u_N\n" + b"\n".join(body))
    with pytest.raises(DatasetError, match=r"line 22 has 2 fields, expected 3 fields \(only the last"):
        load_log(p, columns=["q_m"], time="t_s")


def test_short_row_inside_and_short_last_row_names_the_first(tmp_path):
    p = tmp_path / "bad.csv"
    body = _rows(3000).split(b"\n")
    body[1500] = b"1.5"
    p.write_bytes(b"t_s,q_m,u_N\n" + b"\n".join(body[:-1]) + b"\n3.0,1\n")
    with pytest.raises(DatasetError, match="line 1502 has 1 field,"):
        load_log(p, columns=["q_m"], time="t_s")


def test_complete_rows_rule_headerless():
    assert complete_rows([31] * 5, 31, label="r.csv", first_line=1) == 5
    with pytest.warns(TruncatedRowWarning, match="r.csv: line 5 has 20 fields, expected 31"):
        assert complete_rows([31] * 4 + [20], 31, label="r.csv", first_line=1) == 4
    with pytest.raises(DatasetError, match="r.csv: line 2 has 20 fields"):
        complete_rows([31, 20, 31], 31, label="r.csv", first_line=1)
    with pytest.raises(DatasetError, match="line 2 is empty"):
        complete_rows([31, 0, 31], 31, label="r.csv", first_line=1)
    with pytest.raises(DatasetError, match="only data row"):
        complete_rows([20], 31, label="r.csv", first_line=1)


def test_field_counts_of_a_headerless_file(tmp_path):
    p = tmp_path / "r.csv"
    p.write_bytes(b"1,2,3\r\n4,5,6\n7,8\n \n\n")
    np.testing.assert_array_equal(field_counts(p), [3, 3, 2])
    np.testing.assert_array_equal(field_counts(p, skip=1), [3, 2])
    p.write_bytes(b"1,2,3\n\n4,5,6")
    np.testing.assert_array_equal(field_counts(p), [3, 0, 3])
    p.write_bytes(b"")
    assert field_counts(p).size == 0


def test_cli_reads_a_cut_log_with_one_warning_line(tmp_path):
    src = "datasets/DATA_EMPS.csv"
    text = open(src, "rb").read().split(b"\n")
    p = tmp_path / "cut.csv"
    head = text[:2001]
    last = head[-1].split(b",")
    p.write_bytes(b"\n".join(head[:-1]) + b"\n" + b",".join(last[:2]) + b"\n")
    r = subprocess.run([sys.executable, "-m", "fsnn_toolbox.cli", "fit", str(p), "--time", "t_s",
                        "--position", "qm_m", "--target", "force_N", "--input", "velocity",
                        "--harmonics", "2", "-o", str(tmp_path / "m.json"), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = [x for x in r.stderr.splitlines() if "cut short" in x]
    assert len(lines) == 1 and "line 2001" in lines[0], r.stderr
