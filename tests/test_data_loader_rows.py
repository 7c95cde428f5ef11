"""Ragged rows are located by scanning the file, not by reading pandas' message text."""

from __future__ import annotations

import pytest

from fsnn_toolbox.data import load_log
from fsnn_toolbox.errors import DatasetError


@pytest.mark.parametrize("content, message", [
    # pandas' tokenizer compares with the first data row (3 fields) and blamed line 3 with
    # "expected 3"; the header has 2 and line 2 is the first row that disagrees with it
    (b"t,x\n0,1,5\n1,2,5,6\n2,3\n", "line 2 has 3 fields, expected 2 (as in the header)"),
    (b't,x\n0,"1"\n1,"2,3",4\n2,3\n', "line 3 has 3 fields, expected 2 (as in the header)"),
    (b"t,x\n" + b"0,1\n" * 70000 + b"1,2,3,4\n", "line 70002 has 4 fields, expected 2"),
])
def test_the_first_row_with_too_many_fields_is_named(tmp_path, content, message):
    p = tmp_path / "log.csv"
    p.write_bytes(content)
    with pytest.raises(DatasetError) as exc:
        load_log(p, columns=["t", "x"])
    assert message in str(exc.value) and str(exc.value).startswith(str(p))


def test_the_loader_does_not_parse_pandas_messages():
    import inspect

    from fsnn_toolbox.data import loader

    assert "re.search" not in inspect.getsource(loader) and "Expected (" not in inspect.getsource(loader)
