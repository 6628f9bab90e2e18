"""keytraj.io.short_names: files named by as much of their path as tells them apart."""
from keytraj.io import short_names


def test_short_names():
    assert short_names(["/d/peg/a_1.dat", "/d/peg/a_2.dat"]) == ["a_1.dat", "a_2.dat"]
    # a shared file name keeps as many folders as tell the paths apart
    assert short_names(["/d/a/x.csv", "/d/b/x.csv", "/d/b/y.csv"]) == \
        ["a/x.csv", "b/x.csv", "y.csv"]
    assert short_names(["/a/b/c.dat", "/a/d/c.dat", "/e/d/c.dat"]) == \
        ["b/c.dat", "a/d/c.dat", "e/d/c.dat"]
    assert short_names(["/x.csv", "x.csv"]) == ["/x.csv", "x.csv"]  # one absolute
    assert short_names(["x.csv", "x.csv"]) == ["x.csv", "x.csv"]    # the same path twice
    assert short_names(["1", "2"]) == ["1", "2"]                    # group names
    assert short_names([]) == []
