#!/bin/sh
# man-links.sh SRC DEST -- writes DEST/NAME.3, a one-line ".so man3/PAGE.3",
# for every function NAME that the NAME section of a page SRC/PAGE.3 lists
# besides PAGE itself, the way libpng and zstd install one page per
# function: `man segcast_volume_create` then opens segcast_volume(3).
# The NAME section is the one list of what a page documents (whatis and
# apropos read it too); tests/cli/test_install.py checks that it covers
# every exported symbol.
set -eu
src=$1 dest=$2
for page in "$src"/*.3; do
    base=$(basename "$page" .3)
    # The NAME section: from ".SH NAME" to the next ".SH", up to "\-".
    names=$(sed -n '/^\.SH NAME/,/^\.SH/{/^\.SH/d;p;}' "$page" |
            tr '\n' ' ' | sed 's/\\-.*//' | tr ',' ' ')
    for name in $names; do
        [ "$name" = "$base" ] && continue
        printf '.so man3/%s.3\n' "$base" > "$dest/$name.3"
        chmod 644 "$dest/$name.3"
    done
done
