"""`make install` as a C programmer uses it: into a prefix of their own,
then segcast(3)'s example built with `pkg-config --cflags --libs segcast`
and run against the installed shared library; every exported function has
a man page there (a page or a `.so` link to its group page) that renders;
and every page is dated and versioned from the one release in segcast.h."""
import os
import re
import shutil
import subprocess

import pytest

from conftest import ROOT

# symbols.txt names each symbol with its version (segcast_render@@SEGCAST_0.2
# and the 0.1 compat segcast_render@SEGCAST_0): a page per name.
SYMBOLS = sorted({s.split("@")[0] for s in
                  (ROOT / "tests" / "abi" / "symbols.txt").read_text().split()})
HEADER = (ROOT / "include" / "segcast.h").read_text()
EXAMPLE = re.compile(r'\.\\" example-begin\n(.*?)\.\\" example-end', re.S)


def header_string(name):
    m = re.search(r'^#define %s "([^"]*)"' % name, HEADER, re.M)
    assert m, name
    return m.group(1)


@pytest.fixture(scope="module")
def prefix(tmp_path_factory):
    """A fresh `make install PREFIX=...` of the plain build (build/, which
    make check has built): a build made for /usr/local must install a .pc
    for this prefix."""
    if not shutil.which("make"):
        pytest.skip("make is not installed")
    where = tmp_path_factory.mktemp("prefix")
    # Whatever make (and a sanitizer run) put into the environment would
    # change the build; PREFIX is the one thing given.
    env = {k: v for k, v in os.environ.items()
           if k not in ("B", "MAKEFLAGS", "MFLAGS", "MAKELEVEL", "CFLAGS", "LDFLAGS",
                        "CPPFLAGS", "PREFIX", "DESTDIR", "LIBDIR", "INCDIR", "MANDIR")}
    p = subprocess.run(["make", "-C", str(ROOT), "install", "PREFIX=%s" % where],
                       capture_output=True, text=True, env=env, timeout=900)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return where


def test_pc_points_at_the_prefix(prefix):
    pc = (prefix / "lib" / "pkgconfig" / "segcast.pc").read_text()
    assert "prefix=%s\n" % prefix in pc, pc
    assert "Version: %s\n" % header_string("SEGCAST_VERSION_STRING") in pc, pc


def test_example_builds_with_pkg_config(prefix, tmp_path):
    if not shutil.which("pkg-config"):
        pytest.fail("pkg-config is not installed (tools/setup-deps.sh installs it)")
    env = dict(os.environ, PKG_CONFIG_PATH=str(prefix / "lib" / "pkgconfig"))
    flags = subprocess.run(["pkg-config", "--cflags", "--libs", "segcast"], env=env,
                           capture_output=True, text=True)
    assert flags.returncode == 0, flags.stderr
    assert str(prefix) in flags.stdout, flags.stdout
    text = (prefix / "share" / "man" / "man3" / "segcast.3").read_text()
    src = tmp_path / "example.c"
    src.write_text(EXAMPLE.search(text).group(1).replace("\\-", "-").replace("\\e", "\\"))
    exe = tmp_path / "example"
    # The shell command of segcast(3), word for word; the installed header
    # only (no -I of the tree).
    p = subprocess.run('cc -std=c99 -Wall -Wextra -Werror "%s" $(pkg-config --cflags '
                       '--libs segcast) -o "%s"' % (src, exe), shell=True, env=env,
                       capture_output=True, text=True, cwd=str(tmp_path))
    assert p.returncode == 0, p.stderr
    out = tmp_path / "out.ppm"
    p = subprocess.run([str(exe), str(out)], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, LD_LIBRARY_PATH=str(prefix / "lib")))
    assert p.returncode == 0, p.stderr
    ldd = subprocess.run(["ldd", str(exe)], capture_output=True, text=True,
                         env=dict(os.environ, LD_LIBRARY_PATH=str(prefix / "lib")))
    assert str(prefix / "lib" / "libsegcast.so.0") in ldd.stdout, ldd.stdout
    assert out.read_bytes().startswith(b"P6\n128 128\n255\n")


def rendered(args, cwd):
    p = subprocess.run(args, cwd=str(cwd), capture_output=True, text=True,
                       env=dict(os.environ, MANPAGER="cat", PAGER="cat", MANWIDTH="200"))
    assert p.returncode == 0 and not p.stderr.strip(), (args, p.stderr)
    # Overstrike bold and underline, and hyphenation breaks, undone.
    return re.sub(r".\x08", "", p.stdout).replace("\u2010\n", "")


@pytest.mark.parametrize("symbol", SYMBOLS)
def test_every_symbol_has_a_man_page(prefix, symbol):
    mandir = prefix / "share" / "man"
    page = mandir / "man3" / (symbol + ".3")
    assert page.exists(), "no man page for %s: list it in the NAME of its group page" % symbol
    # .so links resolve from the top of the man hierarchy, as man(1) does.
    if shutil.which("mandoc"):
        text = rendered(["mandoc", "-T", "utf8", "-O", "width=200", str(page)], mandir)
        assert symbol + "(" in text.replace(" (", "("), text[:500]
    if shutil.which("man"):
        text = rendered(["man", "-l", str(page)], mandir)
        assert symbol in text
    if not shutil.which("mandoc") and not shutil.which("man"):
        pytest.fail("neither mandoc nor man is installed (tools/setup-deps.sh installs mandoc)")


def test_pages_dated_from_the_release():
    date = header_string("SEGCAST_VERSION_DATE")
    version = header_string("SEGCAST_VERSION_STRING")
    assert re.fullmatch(r"\d{4}-\d\d-\d\d", date), date
    pages = sorted((ROOT / "man").glob("segcast*.[13]"))
    assert pages
    for page in pages:
        th = page.read_text().splitlines()[0].split()
        assert th[0] == ".TH" and th[3] == date, (page.name, th)
        assert " ".join(th[4:6]) == '"segcast %s"' % version, (page.name, th)


def test_installs_no_benchmark(prefix):
    """The benchmark is segcast-bench of the build tree (tools/bench, make
    bench), not part of what a user installs: no bench program or
    subcommand, none of its options or scene files' machinery in the tool,
    and its experimental entry point (segcast_sample_benchmark) in no
    installed executable or shared library; libsegcast.a alone carries it
    (segcast.h, experimental section)."""
    installed = sorted(str(p.relative_to(prefix)) for p in prefix.rglob("*") if p.is_file())
    assert not [f for f in installed if "bench" in f.lower()], installed
    assert sorted(p.name for p in (prefix / "bin").iterdir()) == ["segcast"]
    tool = prefix / "bin" / "segcast"
    p = subprocess.run([str(tool), "bench", "--help"], capture_output=True, text=True)
    assert p.returncode == 2 and "unknown command" in p.stderr, p.stderr
    data = tool.read_bytes()
    for internal in (b"segcast_sample_benchmark", b"--against-cpu", b"Msamples/s",
                     b"bench-cache/", b"sampling microbenchmark"):
        assert internal not in data, internal
    if not shutil.which("nm"):
        pytest.fail("nm is not installed (binutils)")
    dynamic = subprocess.run(["nm", "-D", "--defined-only", str(prefix / "lib" / "libsegcast.so.0")],
                             capture_output=True, text=True, check=True).stdout
    assert "segcast_render" in dynamic and "segcast_sample_benchmark" not in dynamic
    static = subprocess.run(["nm", "--defined-only", str(prefix / "lib" / "libsegcast.a")],
                            capture_output=True, text=True, check=True).stdout
    assert " T segcast_sample_benchmark" in static
    page = (prefix / "share" / "man" / "man1" / "segcast.1").read_text()
    assert "segcast bench" not in page and "\\-\\-against\\-cpu" not in page
