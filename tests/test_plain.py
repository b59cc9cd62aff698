"""One JSON conversion (issue 19, part 2): ``maxforce._plain.plain`` is what the claims,
criteria, the report's ``results.json`` numbers and certification, the contacts'
provenance and the scene's sections use."""
import dataclasses
import json
import math
import types

import numpy as np
import pytest

import maxforce
from maxforce._plain import plain
from maxforce.contacts import Provenance


@dataclasses.dataclass
class _D:
    a: float
    b: tuple
    hidden: int = dataclasses.field(default=3, metadata={"to_dict": False})


VALUE = {"x": np.float32(1.5), 2: np.int64(7), "flag": np.bool_(True), "arr": np.array([[1, 2]]),
         "bad": [math.nan, -math.inf, np.float64(math.inf)], "d": _D(0.25, (1, np.int8(2))),
         "m": types.MappingProxyType({"k": None, "s": "text"})}


@pytest.mark.parametrize("mode, bad", [("none", [None, None, None]),
                                       ("text", ["nan", "-inf", "inf"]),
                                       ("keep", [math.nan, -math.inf, math.inf])])
def test_plain_is_json_ready_in_each_mode(mode, bad):
    out = plain(VALUE, nonfinite=mode)
    assert out["x"] == 1.5 and type(out["x"]) is float
    assert out["2"] == 7 and type(out["2"]) is int
    assert out["flag"] is True
    assert out["arr"] == [[1, 2]] and out["d"] == {"a": 0.25, "b": [1, 2]}
    assert out["m"] == {"k": None, "s": "text"}
    got = out["bad"]
    assert [g if not (isinstance(g, float) and math.isnan(g)) else "NAN" for g in got] == \
        [b if not (isinstance(b, float) and math.isnan(b)) else "NAN" for b in bad]
    json.dumps(out, allow_nan=(mode == "keep"))       # no other value json cannot write


def test_other_objects_as_asked():
    obj = object()
    assert plain([obj])[0] is obj
    assert plain({"o": obj}, other=str)["o"] == str(obj)
    assert plain(None, other=str) is None and plain("s", other=repr) == "s"


def test_provenance_options_go_through_it():
    p = Provenance("table", options={"cols": np.array([1, 2]), "w": np.float64(0.5),
                                              "on": np.bool_(False), "obj": object})
    d = p.to_dict()["options"]
    assert d["cols"] == [1, 2] and d["w"] == 0.5 and d["on"] is False
    assert d["obj"] == str(object)
    json.dumps(p.to_dict())


def test_report_numbers_name_their_non_finite_values():
    from maxforce.reporting._page import Page

    page = Page("t")
    page.num("a", np.float64(math.inf))
    page.num("b", math.nan, err=np.float32(0.5))
    page.num("c", np.int64(3))
    assert page.numbers == {"a": "inf", "b": "nan", "b.stderr": 0.5, "c": 3}
    assert type(page.numbers["c"]) is int
