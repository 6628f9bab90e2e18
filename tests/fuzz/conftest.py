"""Fixtures of the fuzzing suite: the seed corpus, written once per session."""
import pytest

from fuzz import fuzzlib


@pytest.fixture(scope="session")
def corpus(tmp_path_factory):
    pytest.importorskip("ezc3d")
    pytest.importorskip("rosbags")
    return fuzzlib.make_corpus(tmp_path_factory.mktemp("corpus"))
