"""Step-response CSV reading (model-format §5): good data loads, bad data is located."""
from __future__ import annotations

import pytest

from smcgen.errors import ModelError
from smcgen.model import load_step_response


def _csv(tmp_path, text, name="step.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = "t,u,y\n" + "".join(f"{0.5 * i},{1.0 if i else 0.0},{0.01 * i}\n" for i in range(20))


def test_good_file(tmp_path):
    d = load_step_response(_csv(tmp_path, GOOD))
    assert len(d.t) == 20 and d.u["u"][1] == 1.0 and d.y["y"][3] == pytest.approx(0.03)


def test_mimo_columns(tmp_path):
    text = "t,u1,u2,y1,y2\n" + "".join(f"{i},{int(i > 0)},{int(i > 5)},{i},{2 * i}\n"
                                       for i in range(12))
    d = load_step_response(_csv(tmp_path, text))
    assert set(d.u) == {"u1", "u2"} and set(d.y) == {"y1", "y2"}


@pytest.mark.parametrize("text, where, fragment", [
    (GOOD.replace("1.5,1.0", "0.5,1.0"), ":5:1", "does not increase"),
    (GOOD.replace("0.03\n", "nan\n"), ":5:3", "y is nan"),
    (GOOD.replace("0.03\n", "abc\n"), ":5:3", "'abc' is not a number"),
    ("t,u,y\n0,0,0\n1,1,0\n", ":1:1", "only 2 samples"),
    ("t,u,y\n" + "".join(f"{i},1,{i}\n" for i in range(20)), ":1:2", "no excitation"),
    ("t,v,y\n0,0,0\n", ":1:2", "unknown column 'v'"),
    ("t,u\n0,0\n", ":1:1", "at least one input 'u' and one output 'y'"),
    (GOOD.replace("1.0,0.01", "1.0", 1), ":3:1", "row has 2 values"),
])
def test_bad_files(tmp_path, text, where, fragment):
    p = _csv(tmp_path, text)
    with pytest.raises(ModelError) as info:
        load_step_response(p)
    assert str(info.value).startswith(f"{p}{where}:"), str(info.value)
    assert fragment in str(info.value)
