"""Broken inputs and bad command lines: one "segcast: " line on stderr, exit
1 (2 for usage errors), no crash, no output file left behind."""
import os

import pytest

import make_corpus
from conftest import files_in, one_error_line, run

CORPUS_DIR = None


def _cases():
    import tempfile
    global CORPUS_DIR
    CORPUS_DIR = tempfile.mkdtemp(prefix="segcast-corpus-")
    return make_corpus.cases(CORPUS_DIR)


CASES = _cases()


@pytest.mark.parametrize("name,argv,status", CASES, ids=[c[0] for c in CASES])
def test_broken_input(segcast, name, argv, status):
    before = files_in(CORPUS_DIR)
    p = run(argv)
    one_error_line(p, status)
    assert p.stdout == b"", p.stdout[:200]
    assert files_in(CORPUS_DIR) == before, "output or temporary file left behind"


def test_corpus_dir_is_kept_clean():
    assert not [f for f in files_in(CORPUS_DIR) if ".tmp." in f or f.startswith("out")]


def test_failed_write_leaves_old_file(segcast, tmp_path):
    """A failing render does not touch an existing OUT."""
    out = tmp_path / "keep.png"
    out.write_bytes(b"old")
    p = run(["render", tmp_path / "missing.nrrd", "-o", out])
    one_error_line(p, 1)
    assert out.read_bytes() == b"old"
    assert files_in(tmp_path) == ["keep.png"]


def test_write_error_to_full_device(segcast):
    """Writing to /dev/full fails with one line and status 1."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "wb") as full:
        import subprocess
        from conftest import BIN
        p = subprocess.run([str(BIN), "render", "--phantom", "noise", "--phantom-size",
                            "8", "--size", "64x64", "-o", "-"], stdout=full,
                           stderr=subprocess.PIPE, timeout=60)
    one_error_line(p, 1)
