"""ScreeningResult (keytraj.screening._result): units and significant digits in the table,
and what was flagged kept apart from what a run dropped."""
import json

import numpy as np
import pytest

from keytraj.datasets import faulty_panel
from keytraj.screening import screen
from keytraj.screening._result import format_significant

from .cases import as_demonstrations


@pytest.mark.parametrize("value, text", [
    (0.04, "0.0400"), (0.0412, "0.0412"), (0.6, "0.600"), (-0.037, "-0.0370"),
    (10.74, "10.7"), (10.75, "10.8"), (99.96, "100"), (999.4, "999"), (999.6, "1000"),
    (1142.4, "1142"), (34352.4, "34352"), (1e-4, "0.000100"), (9.4e-5, "9.40e-05"),
    (2.5e9, "2.50e+09"), (1e9, "1.00e+09"), (999999999.0, "999999999"), (0.0, "0"),
    (np.float64(1.5), "1.50"),
    (float("inf"), "inf"), (float("nan"), "nan"),
])
def test_format_significant_by_hand(value, text):
    assert format_significant(value) == text


def test_format_significant_never_shows_a_nonzero_value_as_zero():
    for v in np.geomspace(1e-12, 1e12, 97):
        for sign in (1, -1):
            text = format_significant(sign * v)
            assert float(text) != 0.0
            assert float(text) == pytest.approx(sign * v, rel=5e-3)
    assert format_significant(0.04321, digits=2) == "0.043"
    assert format_significant(7.0, digits=1) == "7"


@pytest.fixture(scope="module")
def stopped_in_metres():
    """6 demonstrations in metres (the mm set / 1000); demonstration 4 stops at 60 %."""
    fs = faulty_panel("stopped", "severe", n_subjects=3, demos_per_subject=2,
                      duration_scale=0.3, random_state=1)
    s = fs.set
    demos = as_demonstrations(s, "dir/p_{}.csv")
    for d in demos:
        d.data[:, :3] /= 1000.0
        d.units = "m"
    return screen(demos), fs.bad, demos


def test_table_states_the_units_and_the_rate(stopped_in_metres):
    res, _, _ = stopped_in_metres
    assert res.rate == 100.0 and res.length_unit == "m"
    lines = res.format_table().splitlines()
    assert lines[1].split() == ["[m/s]", "[m/s^2]", "[m/s^2]", "[m/s^3]", "[m/s^3]",
                                "[m/s^3]", "[1/s]"]
    assert "derivatives at 100 Hz, the learning rate" in res.format_table()
    # every value has 3 significant digits in m: a median speed of about 0.1 m/s is not 0
    row = lines[3].split()
    speed = res.statistics[res.units[0]]["position"]["speed"]["median"]
    assert 0.01 < speed < 1 and row[2] == format_significant(speed)
    assert float(row[2]) == pytest.approx(speed, rel=5e-3)
    doc = json.loads(json.dumps(res.to_dict()))
    assert doc["rate"] == 100.0 and doc["length_unit"] == "m"
    assert doc["quantity_units"]["position"] == {"speed": "m/s", "acceleration": "m/s^2",
                                                 "jerk": "m/s^3", "roughness": "1/s"}
    assert doc["quantity_units"]["orientation"]["jerk"] == "rad/s^3"


def test_quantity_unit_without_known_units_and_bad_names(stopped_in_metres):
    res, _, _ = stopped_in_metres
    assert res.quantity_unit("acceleration", "orientation") == "rad/s^2"
    plain = screen([np.c_[np.arange(50.0), np.arange(50.0) ** 1.5]] * 3, checks=False)
    assert plain.length_unit is None and plain.quantity_unit("speed") == "units/s"
    with pytest.raises(ValueError, match=r"quantity should be one of .*got 'snap'"):
        res.quantity_unit("snap")
    with pytest.raises(ValueError, match=r"block 'position' or 'orientation', got "
                                         r"'speed', 'angle'"):
        res.quantity_unit("speed", "angle")


def test_flagged_is_not_dropped(stopped_in_metres):
    """For a run that did not drop the outliers, the result says they were flagged and
    learned from; for one that dropped them, which; screen alone says only flagged."""
    res, bad, _ = stopped_in_metres
    src = res.sources
    flagged = [src[i] for i in bad]
    assert res.outliers == flagged
    assert res.outcome() == {"flagged": flagged, "dropped": None, "learned_from": None,
                             "flagged_learned_from": None}
    assert res.outcome([]) == {"flagged": flagged, "dropped": [], "learned_from": src,
                               "flagged_learned_from": flagged}
    by_index = res.outcome(list(bad))
    assert by_index == res.outcome(flagged)
    assert by_index["dropped"] == flagged and by_index["flagged_learned_from"] == []
    assert by_index["learned_from"] == [s for s in src if s not in flagged]
    assert res.format_outcome() == [f"flagged as inconsistent: {flagged[0]}"]
    assert res.format_outcome([])[1] == (
        "dropped before learning: none (all 6 learned from, the 1 flagged included; "
        "learn --drop-outliers drops them)")
    assert res.format_outcome(list(bad))[1] == (
        f"dropped before learning: {flagged[0]} (1 of 6; learned from 5)")
    assert json.loads(json.dumps(res.to_dict()))["dropped"] is None
    assert res.to_dict(dropped=list(bad))["dropped"] == flagged
    assert res.to_dict(dropped=[])["outliers"] == flagged
    with pytest.raises(ValueError, match=r"indices into the 6 sources, got 6"):
        res.outcome([6])
    with pytest.raises(ValueError, match=r"indices into the 6 sources, got -1"):
        res.outcome([-1])
    assert res.outcome([0])["dropped"] == [src[0]] and res.outcome([5])["dropped"] == [src[5]]
    with pytest.raises(ValueError, match=r"indices or sources of the screened "
                                         r"demonstrations, got 'other\.csv'"):
        res.outcome(["other.csv"])


def test_nothing_flagged_nothing_dropped():
    s = faulty_panel("clean", n_subjects=3, demos_per_subject=1, duration_scale=0.3,
                     random_state=2).set
    res = screen(s.demonstrations, times=s.times, columns=s.columns)
    assert res.format_outcome() == ["flagged as inconsistent: none"]
    assert res.format_outcome([]) == ["flagged as inconsistent: none",
                                      "dropped before learning: none (all 3 learned from)"]


def test_public_signatures():
    """The public functions take the demonstrations (or values) positionally and every
    option by keyword only, named as documented."""
    import inspect

    from keytraj import screening

    positional = {
        "screen": ["demonstrations"], "motion_statistics": ["demonstrations"],
        "shared_path_check": ["demonstrations"], "warn_if_paths_differ": ["demonstrations"],
        "repair_demonstrations": ["demonstrations"], "robust_outliers": ["values"],
        "upper_outliers": ["values"], "tempo_corrected": ["values", "speeds"],
        "group_labels": ["paths", "regex"], "shape_distances": ["positions"],
        "path_measures": ["positions"], "derivative_magnitudes": ["X", "dt"],
        "consistency_checks": ["smoothed", "raw_uniform", "dt", "columns"],
    }
    for name, first in positional.items():
        params = inspect.signature(getattr(screening, name)).parameters.values()
        assert [p.name for p in params if p.kind is p.POSITIONAL_OR_KEYWORD] == first, name
        assert all(p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) for p in params), name
    with pytest.raises(TypeError):
        screening.robust_outliers([1.0, 2.0, 3.0], 3.5)
    with pytest.raises(TypeError):
        screening.group_labels(["a_s1_.csv"], r"_s(\d)_", False)


def test_the_documented_limits():
    """The rule's constants and defaults are the ones docs/screening.md and the
    docstrings state."""
    import inspect

    from scipy.stats import norm

    from keytraj import screening
    from keytraj.screening._rules import _MAD_CONSTANT

    assert _MAD_CONSTANT == pytest.approx(norm.ppf(0.75), abs=5e-5)
    assert screening.PAPER_AT_SPEED == 2.0 and screening.JERK_TAIL_AT_SPEED == 2.5
    assert screening.CHECK_LIMITS == {
        "jerk_tail": (2.5, None), "orientation_jerk_tail": (2.5, None), "jumps": (3.0, None),
        "shape": (3.0, 0.005), "length": (1.25, None), "start": (3.0, 0.05),
        "end": (3.0, 0.05), "pause": (3.0, 0.05)}
    assert set(screening.CHECKS) == set(screening.CHECK_LIMITS) | {"spikes"}
    assert screening.CRITERIA == ("speed", "acceleration", "jerk", "roughness")
    defaults = {
        "robust_outliers": {"threshold": 3.5, "min_ratio": 1.5},
        "upper_outliers": {"threshold": 3.5, "floor": None},
        "screen": {"threshold": 3.5, "min_ratio": None, "criteria": ("jerk", "roughness"),
                   "smoothing_window": 10, "learning_rate": 100.0, "checks": True},
        "shape_distances": {"n_points": 100}, "shared_path_check": {"n_points": 100},
        "consistency_checks": {"threshold": 3.5, "smoothing_window": 10},
    }
    for name, want in defaults.items():
        params = inspect.signature(getattr(screening, name)).parameters
        assert {k: params[k].default for k in want} == want, name


def test_length_unit_only_when_every_demonstration_states_the_same(stopped_in_metres):
    _, _, demos = stopped_in_metres
    from keytraj.io import Demonstration

    mixed = [Demonstration(d.time, d.data, d.columns, d.source, "mm" if i == 3 else "m")
             for i, d in enumerate(demos)]
    assert screen(mixed, checks=False).length_unit is None
    assert screen(demos, checks=False).length_unit == "m"
    assert screen([np.asarray(d.data) for d in demos], checks=False).length_unit is None


def _hand_made_result(**kw):
    """A result of three demonstrations with round statistics (only the table's fields)."""
    from keytraj.screening import ScreeningResult

    def st(s, a, ap, j, jp, jpp):
        return {"speed": {"median": s}, "acceleration": {"median": a, "p95": ap},
                "jerk": {"median": j, "p95": jp, "p99": jpp}, "roughness": j / a}

    units = ["a.csv", "b.csv", "long_name.csv"]
    args = dict(  # noqa: C408  (the dataclass's fields, as keywords)
        samples=[], sources=units, groups=None, units=units,
        statistics={"a.csv": {"n_demos": 1, "position": st(0.04, 0.6, 2.5, 33.0, 120.0, 250.0)},
                    "b.csv": {"n_demos": 1, "position": st(0.0412, 0.61, 2.4, 35.5, 118.0,
                                                           240.0)},
                    "long_name.csv": {"n_demos": 1, "position": st(0.05, 0.7, 3.1, 99.5, 400.0,
                                                                   1234.5)}},
        scores={"a.csv": {"jerk": {"z": -0.5}}, "b.csv": {"jerk": {"z": 0.0}},
                "long_name.csv": {"jerk": {"z": float("inf")}}},
        flagged=["long_name.csv"], outliers=["long_name.csv"],
        rule={"criteria": ["jerk"], "threshold": 3.5, "min_ratio": 1.5, "applied": True},
        reasons={"long_name.csv": ["median jerk 2.9x the median demonstration's"]},
        rate=100.0, length_unit="m")
    args.update(kw)
    return ScreeningResult(**args)


def test_format_table_by_hand():
    """Every column as wide as its widest cell, the names left-aligned and the numbers
    right-aligned, three significant digits in the units of the units row, z with two
    decimals or inf."""
    expected = """\
unit           demos  speed med  acc med  acc p95  jerk med  jerk p95  jerk p99  rough  z jerk     flag
                          [m/s]  [m/s^2]  [m/s^2]   [m/s^3]   [m/s^3]   [m/s^3]  [1/s]
-------------  -----  ---------  -------  -------  --------  --------  --------  -----  ------  -------
a.csv              1     0.0400    0.600     2.50      33.0       120       250   55.0   -0.50
b.csv              1     0.0412    0.610     2.40      35.5       118       240   58.2    0.00
long_name.csv      1     0.0500    0.700     3.10      99.5       400      1234    142     inf  OUTLIER
rule: jerk: modified z-score of the log > 3.5 and > 1.5 x the median unit (derivatives at \
100 Hz, the learning rate; rough = med|j| / med|a|)
flagged as inconsistent: long_name.csv
  long_name.csv: median jerk 2.9x the median demonstration's"""
    assert _hand_made_result().format_table() == expected
    plain = _hand_made_result(rate=None, length_unit=None, flagged=[], outliers=[],
                              reasons={}).format_table().splitlines()
    assert plain[1].split()[0] == "[units/s]" and "derivatives at" not in plain[6]
    assert plain[-1] == "flagged as inconsistent: none"


def test_to_dict_makes_json_values():
    """inf and -inf as strings, NaN as null, NumPy scalars as Python ones, tuples as
    lists, keys as strings."""
    res = _hand_made_result(check_scores={"jumps": {"z": [np.inf, -np.inf, np.nan, 1.5],
                                                    "flags": (np.bool_(True), False),
                                                    "n": np.int64(3)}},
                            spikes={1: np.int64(4)})
    doc = res.to_dict()
    assert json.loads(json.dumps(doc)) == doc
    assert doc["checks"]["jumps"] == {"z": ["inf", "-inf", None, 1.5], "flags": [True, False],
                                      "n": 3}
    assert type(doc["checks"]["jumps"]["flags"][0]) is bool
    assert type(doc["checks"]["jumps"]["n"]) is int
    assert doc["spikes"] == {"1": 4}
    assert doc["scores"]["long_name.csv"]["jerk"]["z"] == "inf"
    assert doc["quantity_units"] == {} and doc["length_unit"] == "m"


def test_pooled_without_the_block_is_empty(stopped_in_metres):
    res, _, _ = stopped_in_metres
    u = res.units[0]
    assert res.pooled(u, "jerk").shape == res.samples[0].position["jerk"].shape
    no_angles = screen([np.c_[np.arange(50.0), np.arange(50.0) ** 1.5]] * 3, checks=False)
    assert no_angles.pooled(no_angles.units[0], "jerk", "orientation").shape == (0,)
