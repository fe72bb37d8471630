"""The standard scenes are defined in the project itself (docs/scenes.md),
and nothing in the tree points outside it: users of the project have no
folder of the development machine beside their checkout."""
import re
import subprocess

from conftest import ROOT

SCENES = ROOT / "docs" / "scenes.md"
# Spelled in two parts so that this file does not match itself.
OUTSIDE = re.compile(re.escape("../" + "shared") + "|" + re.escape("/work/" + "shared"))


def tracked_text_files():
    out = subprocess.run(["git", "ls-files", "-z"], cwd=str(ROOT), capture_output=True)
    if out.returncode == 0:
        names = [n for n in out.stdout.decode().split("\0") if n]
    else:  # an exported tree without git: every file outside build/
        names = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
                 if p.is_file() and p.relative_to(ROOT).parts[0] not in ("build", ".git")]
    for name in names:
        path = ROOT / name
        if not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data[:8192]:
            continue  # binary: images, golden floats
        yield name, data.decode("utf-8", "replace")


def test_no_reference_outside_the_project():
    found = ["%s:%d: %s" % (name, n + 1, line.strip())
             for name, text in tracked_text_files()
             for n, line in enumerate(text.splitlines()) if OUTSIDE.search(line)]
    assert not found, "\n".join(found)


def test_scenes_doc_defines_every_scene_of_the_cli():
    text = SCENES.read_text()
    table = (ROOT / "tools" / "scenes" / "scenes.c").read_text()
    names = re.findall(r'^\s*\{"([a-z0-9-]+)", "', table, re.M)
    assert len(names) >= 5, names
    for name in names:
        assert re.search(r"^(##|-) *%s\b" % re.escape(name), text, re.M), name
    # What the scenes name is defined here too: the TF, metrics, protocol.
    for heading in ('The transfer function "mri-soft"', "Error metrics", "Timing protocol"):
        assert heading in text, heading


def test_references_name_the_project_copy():
    for rel in ("README.md", "lib/presets.c", "tools/scenes/scenes.c",
                "tools/scenes/scenes.h", "tools/bench/bench.mk", "tools/report/measure.py"):
        assert "docs/scenes.md" in (ROOT / rel).read_text(), rel
