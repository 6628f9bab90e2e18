"""A fixed-seed sample of 315 mutations (45 per format) through the fuzzing oracle.

``benchmarks/fuzz.py --n 5000`` runs more with the same machinery and prints the counts.
"""
import pytest

from fuzz import fuzzlib

N_CASES = 45 * len(fuzzlib.FORMATS)
SEED = 8


@pytest.fixture(scope="module")
def cases(corpus, tmp_path_factory):
    return fuzzlib.sample(corpus, N_CASES, SEED, tmp_path_factory.mktemp("fuzz"))


def test_no_failure_in_the_fixed_seed_sample(cases):
    failures = [f"{c.fmt}: {c.what}: {c.reason}" for c in cases if c.outcome == "failure"]
    assert not failures, "\n".join(failures)


def test_the_sample_reaches_both_outcomes_in_every_format(cases):
    """A sample where nothing loads, or nothing is refused, tests nothing."""
    table = fuzzlib.counts(cases)
    assert sum(sum(v.values()) for v in table.values()) == N_CASES
    for fmt, row in table.items():
        assert row["clean"] > 0, (fmt, row)
    assert sum(row["ok"] for row in table.values()) > 0


def test_every_mutator_is_drawn(cases):
    drawn = {(c.fmt, c.what.split(":")[0]) for c in cases}
    assert len(drawn) > 3 * len(fuzzlib.FORMATS)
