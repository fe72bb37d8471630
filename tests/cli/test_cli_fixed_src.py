"""Fixed SRC takes the first sample of each segment (segcast.h): the CLI
refuses a representative it would ignore, and its statistics name the one
it takes."""
import json

import pytest

from conftest import one_error_line, run

SCENE = ["--phantom", "shepp-logan", "--phantom-size", "24", "--size", "16x16",
         "--method", "src-fixed", "-n", "4"]


@pytest.mark.parametrize("rep", ["last", "mean"])
def test_other_representatives_refused(segcast, tmp_path, rep):
    out = tmp_path / "out.png"
    line = one_error_line(run(["render"] + SCENE + ["--representative", rep, "-o", out]), 2)
    assert "--representative " + rep in line and "src-fixed" in line, line
    assert not out.exists()


def stats_of(p):
    return json.loads(p.stderr.decode().strip().splitlines()[-1])


def test_first_and_default_are_the_same(segcast, tmp_path):
    a = run(["render"] + SCENE + ["--stats", "-o", tmp_path / "a.png"], check=0)
    b = run(["render"] + SCENE + ["--representative", "first", "--stats",
                                  "-o", tmp_path / "b.png"], check=0)
    assert stats_of(a)["representative"] == "first"
    assert stats_of(b)["representative"] == "first"
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_adaptive_src_keeps_every_representative(segcast, tmp_path):
    for rep in ("last", "first", "mean"):
        p = run(["render", "--phantom", "shepp-logan", "--phantom-size", "24", "--size", "8x8",
                 "--method", "src", "--representative", rep, "--stats",
                 "-o", tmp_path / ("%s.png" % rep)], check=0)
        assert stats_of(p)["representative"] == rep
