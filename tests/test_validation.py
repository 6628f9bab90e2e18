"""The declared parameter checks of keytraj._validation."""
import numpy as np
import pytest

from keytraj._validation import Interval, Options, validate_params


def test_an_interval_checks_type_bounds_and_openness_and_converts():
    assert Interval(int, 2).check(np.int64(3), "k") == 3
    assert type(Interval(int, 2).check(np.int64(3), "k")) is int
    assert Interval(float, 0.0, 1.0, low_open=True).check(1, "p") == 1.0
    with pytest.raises(ValueError, match=r"^p=0\.0 should be > 0\.0\.$"):
        Interval(float, 0.0, 1.0, low_open=True).check(0, "p")
    with pytest.raises(ValueError, match=r"^p=1\.0 should be < 1\.0\.$"):
        Interval(float, 0.0, 1.0, high_open=True).check(1.0, "p")
    with pytest.raises(TypeError, match=r"^k should be an integer, got True of type bool\.$"):
        Interval(int, 0).check(True, "k")
    with pytest.raises(ValueError, match=r"^x=nan should be finite\.$"):
        Interval(float).check(float("nan"), "x")
    assert Interval(float, 0.0, 1.0, low_open=True).describe() == "a real number in (0.0, 1.0]"
    assert Interval(int, 2).describe() == "an integer >= 2"
    assert Interval(float, None, 3.0, high_open=True).describe() == "a real number < 3.0"


def test_validate_params_tries_each_alternative_and_passes_unconstrained_names():
    constraints = {"band": [None, Options("auto"), Interval(float, 0.0)],
                   "k": [Interval(int, 1)]}
    out = validate_params({"band": "auto", "k": np.int32(4), "free": object}, constraints)
    assert out["band"] == "auto" and out["k"] == 4 and out["free"] is object
    assert validate_params({"band": None, "k": 1}, constraints)["band"] is None
    assert validate_params({"band": 2, "k": 1}, constraints)["band"] == 2.0
    # a number out of range gets the range's own message, a wrong word the list
    with pytest.raises(ValueError, match=r"^band=-1\.0 should be >= 0\.0\.$"):
        validate_params({"band": -1, "k": 1}, constraints)
    with pytest.raises(ValueError, match=r"^band should be 'auto' or a real number >= 0\.0, "
                                         r"got 'wide'\.$"):
        validate_params({"band": "wide", "k": 1}, constraints)
    with pytest.raises(TypeError, match=r"^k should not be None\.$"):
        validate_params({"band": None, "k": None}, constraints)
