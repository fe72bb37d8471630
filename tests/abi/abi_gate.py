#!/usr/bin/env python3
"""The ABI gate of `make check`: LIBRARY against every released baseline.

usage: abi_gate.py LIBRARY [HEADERS_DIR]     (exit 0: compatible)

For each tests/abi/libsegcast-VERSION.abi (abidw of a released
libsegcast.so, with its header beside it as segcast-VERSION.h):

1. A different soname means the major version was bumped on purpose: that
   baseline no longer binds anything and is skipped, with a note.
2. abidiff --no-added-syms: any reported change fails (removed or changed
   functions, changed types reachable from them).  Additions are the way
   the ABI grows and pass; so do changes libabigail rates harmless (an
   enumerator appended to segcast_status).
3. The struct layouts of the baseline.  libabigail (2.2) does not compare a
   function whose default symbol version moved to a later node: it matches
   the old name to the compat alias and reports nothing even for a changed
   signature.  So each public struct of the baseline (segcast_settings,
   segcast_stats) is checked member by member (name, offset, type) against
   LIBRARY's DWARF: either a frozen copy sc_<struct minus "segcast_">_<VERSION
   with "_" for ".">, e.g. sc_settings_0_1 (lib/compat_0_1.c), equals it
   exactly, or the current struct starts with all its members at the same
   offsets (a sized struct grows only at its end).
4. No function joins a version node the baseline released: a function
   added later must be in a later node (lib/segcast.map), so a program
   that needs it fails to load on an old library by version.

Regenerate nothing here: a baseline is written once, at release, by
`make abi-baseline` from the released build.
"""
import glob
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
PUBLIC_STRUCTS = ("segcast_settings", "segcast_stats")


def abidw(library):
    out = subprocess.run(["abidw", "--no-corpus-path", "--short-locs", library],
                         check=True, capture_output=True, text=True).stdout
    return ET.fromstring(out)


class Types:
    """Struct layouts of one abidw corpus, with member types by name."""

    def __init__(self, root):
        self.by_id = {}
        self.structs = {}
        for el in root.iter():
            if "id" in el.attrib:
                self.by_id.setdefault(el.attrib["id"], el)
            if el.tag == "class-decl" and el.get("is-declaration-only") != "yes":
                self.structs.setdefault(el.get("name"), el)

    def type_name(self, type_id, depth=0):
        el = self.by_id.get(type_id)
        if el is None or depth > 20:
            return "?"
        if el.tag == "pointer-type-def":
            return self.type_name(el.get("type-id"), depth + 1) + "*"
        if el.tag == "qualified-type-def":
            const = "const " if el.get("const") == "yes" else ""
            return const + self.type_name(el.get("type-id"), depth + 1)
        if el.tag == "array-type-def":
            return "%s[%s bits]" % (self.type_name(el.get("type-id"), depth + 1),
                                    el.get("size-in-bits"))
        if el.tag == "typedef-decl":
            # uint32_t and friends: the typedef's name is the contract.
            return el.get("name")
        return el.get("name") or el.tag

    def layout(self, name):
        """[(member, offset in bits, type name)], struct size in bits; None if absent."""
        el = self.structs.get(name)
        if el is None:
            return None
        members = []
        for dm in el.findall("data-member"):
            var = dm.find("var-decl")
            members.append((var.get("name"), int(dm.get("layout-offset-in-bits")),
                            self.type_name(var.get("type-id"))))
        return members, int(el.get("size-in-bits"))


def first_difference(now, was):
    """The first member (or the size) where two layouts part."""
    for i in range(max(len(now[0]), len(was[0]))):
        a = now[0][i] if i < len(now[0]) else None
        b = was[0][i] if i < len(was[0]) else None
        if a != b:
            return "member %d: now %s, was %s" % (i, a, b)
    return "size: now %d bits, was %d" % (now[1], was[1])


def check_layouts(version, old, new):
    problems = []
    for struct in PUBLIC_STRUCTS:
        was = old.layout(struct)
        if was is None:
            continue
        frozen = "sc_%s_%s" % (struct[len("segcast_"):], version.replace(".", "_"))
        copy = new.layout(frozen)
        if copy is not None:
            if copy != was:
                problems.append("%s: the frozen copy %s differs from the %s layout: %s"
                                % (struct, frozen, version, first_difference(copy, was)))
            continue
        now = new.layout(struct)
        if now is None:
            problems.append("%s: gone, and no frozen copy %s" % (struct, frozen))
        elif now[0][:len(was[0])] != was[0]:
            problems.append("%s: the %s members are not a prefix of the current ones, and "
                            "there is no frozen copy %s: %s"
                            % (struct, version, frozen, first_difference(now, was)))
    return problems


def symbols(root):
    return {(e.get("name"), e.get("version")) for e in root.iter("elf-symbol")}


def check_nodes(version, old_root, new_root):
    old = symbols(old_root)
    released = {v for _, v in old}
    return ["%s@%s: added to the node %s released, not to a new one (lib/segcast.map)"
            % (n, v, version) for n, v in sorted(symbols(new_root) - old) if v in released]


def main(argv):
    if len(argv) not in (2, 3):
        sys.stderr.write(__doc__)
        return 2
    library = argv[1]
    headers = argv[2] if len(argv) == 3 else os.path.join(HERE, "..", "..", "include")
    new_root = abidw(library)
    new = Types(new_root)
    baselines = sorted(glob.glob(os.path.join(HERE, "libsegcast-*.abi")))
    if not baselines:
        print("abi-gate: no baseline in %s" % HERE)
        return 1
    failed = 0
    for path in baselines:
        version = re.search(r"libsegcast-(.*)\.abi$", path).group(1)
        old_root = ET.parse(path).getroot()
        if old_root.get("soname") != new_root.get("soname"):
            print("abi-gate: %s: soname %s -> %s, a deliberate major bump: baseline skipped"
                  % (version, old_root.get("soname"), new_root.get("soname")))
            continue
        diff = subprocess.run(["abidiff", "--no-added-syms", "--drop-private-types",
                               "--headers-dir2", headers, path, library],
                              capture_output=True, text=True)
        problems = []
        if diff.returncode != 0:
            problems.append("abidiff (status %d):\n%s%s" % (diff.returncode, diff.stdout,
                                                             diff.stderr))
        problems += check_layouts(version, Types(old_root), new)
        problems += check_nodes(version, old_root, new_root)
        if problems:
            failed += 1
            print("abi-gate: %s: INCOMPATIBLE with %s" % (library, version))
            for p in problems:
                print("  " + p.replace("\n", "\n  "))
        else:
            print("abi-gate: %s: compatible with %s" % (library, version))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
