"""The package's one atomic writer (cmoffset.atomic): a part file beside the target, moved over it
only when complete; nothing half-written, and no part file, is ever left behind."""

import numpy as np
import pandas as pd
import pytest

from cmoffset.atomic import (
    copy_file_atomic,
    replacing,
    write_bytes_atomic,
    write_csv_atomic,
    write_json_atomic,
)


def test_replacing_moves_the_part_file_over_the_target(tmp_path):
    dest = tmp_path / "sub" / "a.txt"
    with replacing(dest) as part:
        assert part.parent == dest.parent and part.name.startswith("a.txt.") and part.suffix == ".part"
        assert not dest.exists()
        part.write_text("new")
    assert dest.read_text() == "new" and list(dest.parent.iterdir()) == [dest]


def test_replacing_leaves_the_target_as_it_was_on_an_error(tmp_path):
    dest = tmp_path / "a.txt"
    dest.write_text("old")
    with pytest.raises(ValueError, match="corrupt"):
        with replacing(dest) as part:
            part.write_text("half")
            raise ValueError("corrupt")
    assert dest.read_text() == "old" and list(tmp_path.iterdir()) == [dest]


def test_csv_is_the_tables_text_after_its_head(tmp_path):
    df = pd.DataFrame({"a": [1.0, 2.5], "b": ["x", "y"]})
    p = write_csv_atomic(tmp_path / "t.csv", df, head="# note\n", float_format="%.3f")
    assert p.read_text() == "# note\n" + df.to_csv(index=False, float_format="%.3f")
    assert write_csv_atomic(tmp_path / "u.csv", df).read_text() == df.to_csv(index=False)
    assert write_csv_atomic(tmp_path / "v.csv", df, index=True).read_text() == df.to_csv()


def test_copy_and_bytes_and_json(tmp_path):
    src = write_bytes_atomic(tmp_path / "s.bin", [b"ab", b"", b"cd"])
    assert src.read_bytes() == b"abcd"
    assert copy_file_atomic(src, tmp_path / "d.bin").read_bytes() == b"abcd"
    j = write_json_atomic(tmp_path / "x.json", {"v": np.float64(np.nan), "n": np.int64(3)})
    assert j.read_text() == '{\n  "v": null,\n  "n": 3\n}\n'
    assert not list(tmp_path.glob("*.part"))
