#!/usr/bin/env python3
"""make_corpus.py DIR -- writes broken inputs for the CLI into DIR and
prints nothing; cases(DIR) returns (name, argv, exit status) for each: a
broken file must give exactly one "segcast: " line, exit 1 (2 for usage
errors), and leave no output file.  Used by test_cli_errors.py."""
import bz2
import gzip
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import volgen as g  # noqa: E402


def _files():
    """name -> bytes of every broken file."""
    f = {}
    good, _ = g.nrrd_bytes((4, 4, 4), "uint8")
    f["nrrd_truncated.nrrd"] = good[:-10]
    f["nrrd_header_only.nrrd"] = good[:good.index(b"\n\n") + 2]
    f["nrrd_no_blank_line.nrrd"] = good[:good.index(b"\n\n") + 1]
    f["nrrd_sizes_exceed.nrrd"] = good.replace(b"sizes: 4 4 4", b"sizes: 4 4 400")
    f["nrrd_zero_dim.nrrd"] = good.replace(b"sizes: 4 4 4", b"sizes: 4 0 4")
    f["nrrd_negative_dim.nrrd"] = good.replace(b"sizes: 4 4 4", b"sizes: 4 -4 4")
    f["nrrd_overflow_dim.nrrd"] = good.replace(
        b"sizes: 4 4 4", b"sizes: 4 4 99999999999999999999999")
    f["nrrd_huge_dims.nrrd"] = good.replace(b"sizes: 4 4 4", b"sizes: 65536 65536 65536")
    f["nrrd_two_sizes.nrrd"] = good.replace(b"sizes: 4 4 4", b"sizes: 4 4")
    f["nrrd_dimension_2.nrrd"] = good.replace(b"dimension: 3", b"dimension: 2")
    f["nrrd_unknown_type.nrrd"] = good.replace(b"type: uint8", b"type: quaternion")
    f["nrrd_block_type.nrrd"] = good.replace(b"type: uint8", b"type: block")
    f["nrrd_unknown_encoding.nrrd"] = good.replace(b"encoding: raw", b"encoding: bzip2")
    f["nrrd_ascii_encoding.nrrd"] = good.replace(b"encoding: raw", b"encoding: ascii")
    f["nrrd_no_type.nrrd"] = good.replace(b"type: uint8\n", b"")
    f["nrrd_twice.nrrd"] = good.replace(b"encoding: raw", b"encoding: raw\nencoding: raw")
    f["nrrd_bad_spacing.nrrd"] = good.replace(b"spacings: 1 1 1", b"spacings: 1 0 1")
    f["nrrd_nan_spacing.nrrd"] = good.replace(b"spacings: 1 1 1", b"spacings: 1 nan 1")
    f["nrrd_bad_magic.nrrd"] = b"NRRD0009" + good[8:]
    f["nrrd_no_endian.nrrd"] = g.nrrd_bytes((2, 2, 2), "uint16")[0].replace(
        b"endian: little\n", b"")
    f["nrrd_bad_endian.nrrd"] = g.nrrd_bytes((2, 2, 2), "uint16")[0].replace(
        b"endian: little", b"endian: middle")
    f["nrrd_data_list.nhdr"] = g.nrrd_bytes((2, 2, 2), "uint8", data_file="LIST")[0]
    f["nrrd_missing_data.nhdr"] = g.nrrd_bytes((2, 2, 2), "uint8",
                                               data_file="does-not-exist.raw")[0]
    f["nrrd_device_data.nhdr"] = g.nrrd_bytes((2, 2, 2), "uint8", data_file="/dev/zero")[0]
    gz, _ = g.nrrd_bytes((8, 8, 8), "uint8", encoding="gzip")
    head = gz.index(b"\n\n") + 2
    f["nrrd_gzip_truncated.nrrd"] = gz[:head + (len(gz) - head) // 2]
    f["nrrd_gzip_corrupt.nrrd"] = gz[:head + 12] + bytes(
        b ^ 0x5a for b in gz[head + 12:head + 40]) + gz[head + 40:]
    f["nrrd_gzip_short.nrrd"] = gz.replace(b"sizes: 8 8 8", b"sizes: 8 8 9")
    f["nrrd_gzip_long.nrrd"] = gz.replace(b"sizes: 8 8 8", b"sizes: 8 8 7")
    f["nrrd_gzip_garbage.nrrd"] = gz[:head] + b"\x1f\x8b\x08\x00garbage-garbage"
    f["nrrd_binary_header.nrrd"] = b"NRRD0004\n\x00\xff\xfe\x01\n\n"
    f["nrrd_empty.nrrd"] = b""

    nii = g.nifti_bytes((4, 4, 4), "uint8")
    f["nifti_truncated.nii"] = nii[:-5]
    f["nifti_header_truncated.nii"] = nii[:200]
    f["nifti_zero_dim.nii"] = g.nifti_bytes((4, 4, 4), "uint8", vals=[0] * 64)[:42] + \
        struct.pack("<h", 0) + nii[44:]
    f["nifti_negative_dim.nii"] = nii[:44] + struct.pack("<h", -3) + nii[46:]
    f["nifti_4d.nii"] = g.nifti_bytes((2, 2, 2, 2), "uint8", vals=[0] * 16, ndim=4)
    f["nifti_bad_ndim.nii"] = nii[:40] + struct.pack("<h", 9) + nii[42:]
    f["nifti_rgb.nii"] = g.nifti_bytes((2, 2, 2), "uint8", vals=[0] * 8, datatype=128,
                                       bitpix=24)
    f["nifti_complex.nii"] = g.nifti_bytes((2, 2, 2), "uint8", vals=[0] * 8, datatype=32,
                                           bitpix=64)
    f["nifti_bad_bitpix.nii"] = g.nifti_bytes((2, 2, 2), "uint8", vals=[0] * 8, bitpix=16)
    f["nifti_pair.nii"] = g.nifti_bytes((2, 2, 2), "uint8", vals=[0] * 8, magic=b"ni1\0")
    f["nifti_bad_magic.nii"] = g.nifti_bytes((2, 2, 2), "uint8", vals=[0] * 8,
                                             magic=b"xyz\0")
    f["nifti_bad_offset.nii"] = g.nifti_bytes((2, 2, 2), "uint8", vals=[0] * 8,
                                              vox_offset=100.0)
    f["nifti_zero_pixdim.nii"] = g.nifti_bytes((2, 2, 2), "uint8", vals=[0] * 8,
                                               spacing=(1.0, 0.0, 1.0))
    niigz = g.nifti_bytes((8, 8, 8), "uint8", gz=True)
    f["nifti_gz_truncated.nii.gz"] = niigz[:len(niigz) // 2]
    f["nifti_gz_corrupt.nii.gz"] = niigz[:20] + bytes(b ^ 0xa5 for b in niigz[20:40]) + \
        niigz[40:]
    f["nifti_gz_long.nii.gz"] = gzip.compress(g.nifti_bytes((8, 8, 8), "uint8") + b"x" * 10)

    # Issue 13: the new formats, broken.
    f["nifti_cifti2.nii"] = g.nifti2_bytes((1, 1, 1, 1, 3, 4), "float32", vals=[0.0] * 12,
                                           intent=3006)
    f["nifti2_bad_magic.nii"] = g.nifti2_bytes((2, 2, 2), "uint8", magic=b"n+2\0\n\n\x1a\n")
    f["nifti2_truncated.nii"] = g.nifti2_bytes((4, 4, 4), "uint8")[:-3]
    f["nifti_image_alone.img"] = bytes(64)
    f["nifti_pair_no_image.hdr"] = g.nifti_bytes((2, 2, 2), "uint8", vals=[0] * 8,
                                                 magic=b"ni1\0")[:348]
    f["nrrd_rgba_kinds.nrrd"] = good.replace(b"dimension: 3",
                                             b"dimension: 3\nkinds: RGBA-color domain domain")
    f["nrrd_4d_two_axes.nrrd"] = good.replace(b"dimension: 3", b"dimension: 4").replace(
        b"sizes: 4 4 4", b"sizes: 2 2 4 4").replace(b"spacings: 1 1 1", b"spacings: 1 1 1 1")
    f["nrrd_none_axis.nrrd"] = good.replace(b"spacings: 1 1 1", b"space: RAS\n"
                                            b"space directions: none (0,1,0) (0,0,1)")
    f["nrrd_parallel_axes.nrrd"] = good.replace(b"spacings: 1 1 1", b"space: LPS\n"
                                                b"space directions: (1,0,0) (2,0,0) (0,0,1)")
    f["nrrd_bad_origin.nrrd"] = good.replace(b"spacings: 1 1 1", b"space: LPS\n"
                                             b"space origin: (1,2)")
    head = good[:good.index(b"\n\n") + 2]
    f["nrrd_hex_bad.nrrd"] = head.replace(b"encoding: raw", b"encoding: hex") + b"0a1bzz" * 40
    f["nrrd_ascii_short.nrrd"] = head.replace(b"encoding: raw", b"encoding: ascii") + \
        b"1 2 3\n"
    f["nrrd_ascii_range.nrrd"] = head.replace(b"encoding: raw", b"encoding: ascii") + \
        b"300 " * 64
    f["nrrd_bzip2_truncated.nrrd"] = head.replace(b"encoding: raw", b"encoding: bzip2") + \
        bz2.compress(bytes(64))[:20]
    f["nrrd_list_missing.nhdr"] = head[:-1].replace(b"encoding: raw\n", b"encoding: raw\n") + \
        b"data file: LIST\nnot-here-0.raw\nnot-here-1.raw\nnot-here-2.raw\nnot-here-3.raw\n"
    f["nrrd_pattern_two_d.nhdr"] = head[:-1] + b"data file: s%d%d.raw 1 4 1\n"
    f["nrrd_pattern_count.nhdr"] = head[:-1] + b"data file: s%03d.raw 1 4 0\n"
    f["tf_colorspace.json"] = b'{"ColorSpace": "Step", "RGBPoints": [0, 1, 1, 1, 1, 0, 0, 0],' \
        b' "Points": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}'
    f["tf_normalized_range.tf"] = b"normalized\n0 0\n2 1\n"
    f["tf_bad_directive.tf"] = b"colorspace Rainbow\n0 0\n1 1\n"

    f["garbage.bin"] = bytes((i * 7919) % 251 for i in range(3000))
    f["raw_short.raw"] = bytes(100)

    f["tf_unsorted.tf"] = b"0 0\n100 0.5\n50 0.7\n0 1 1 1\n"
    f["tf_range.tf"] = b"0 0\n100 1.5\n0 1 1 1\n"
    f["tf_colour_range.tf"] = b"0 0\n100 1\n0 1 -0.5 1\n"
    f["tf_three_numbers.tf"] = b"0 0 0\n"
    f["tf_not_number.tf"] = b"0 zero\n"
    f["tf_no_opacity.tf"] = b"0 1 1 1\n255 0 0 0\n"
    f["tf_equal_values.tf"] = b"0 0\n0 1\n0 0.5\n"  # two make a step; three are an error
    f["tf_bad.json"] = b'[{"RGBPoints": [0, 1, 1, 1, "x"]}]'
    f["tf_unterminated.json"] = b'{"RGBPoints": [0, 1, 1, 1, 255, 0, 0, 0], "Points": [0, 0'
    f["tf_rgb_not4.json"] = b'{"RGBPoints": [0, 1, 1], "Points": [0, 0, 0.5, 0]}'
    f["tf_unsorted.json"] = b'{"RGBPoints": [9, 1, 1, 1, 3, 0, 0, 0], "Points": [0, 0, 0.5, 0]}'
    f["tf_deep.json"] = b'{"x": ' + b"[" * 100000 + b"]" * 100000 + b"}"
    return f


def write(directory):
    for name, data in _files().items():
        with open(os.path.join(directory, name), "wb") as fh:
            fh.write(data)


def cases(directory):
    """(name, argv, status): every broken file, and usage errors."""
    write(directory)
    p = lambda n: os.path.join(directory, n)  # noqa: E731
    out = p("out.png")
    c = []
    for name in sorted(_files()):
        if name.startswith(("nrrd_", "nifti", "garbage")):
            c.append((name, ["render", p(name), "-o", out, "--size", "16x16"], 1))
            c.append((name + ":info", ["info", p(name)], 1))
        elif name.startswith("tf_"):
            c.append((name, ["render", "--phantom", "noise", "--phantom-size", "8",
                             "--tf", p(name), "-o", out, "--size", "8x8"], 1))
    c.append(("raw_short", ["render", p("raw_short.raw"), "--dims", "8,8,8", "-o", out], 1))
    c.append(("raw_offset", ["render", p("raw_short.raw"), "--dims", "4,5,5",
                             "--offset", "1", "-o", out], 1))
    c.append(("raw_max_bytes", ["render", p("raw_short.raw"), "--dims", "10,10,1",
                                "--max-bytes", "99", "-o", out], 1))
    c.append(("missing_file", ["render", p("nope.nrrd"), "-o", out], 1))
    c.append(("directory", ["render", directory, "-o", out], 1))
    c.append(("unknown_preset", ["render", "--phantom", "noise", "--phantom-size", "8",
                                 "--tf", "no-such-tf", "-o", out], 1))
    c.append(("unknown_phantom", ["render", "--phantom", "nope", "-o", out], 1))
    c.append(("up_parallel", ["render", "--phantom", "noise", "--phantom-size", "8",
                              "--look", "+z", "--up", "-z", "-o", out], 1))
    c.append(("unknown_opencl_device", ["render", "--phantom", "noise", "--phantom-size", "8",
                               "--device", "no-such-device-xyz", "--backend", "opencl",
                               "-o", out], 1))
    c.append(("no_dir", ["render", "--phantom", "noise", "--phantom-size", "8",
                         "-o", p("no/such/dir/out.png")], 1))
    c.append(("tf_unknown", ["tf", "no-such-tf"], 1))
    c.append(("phantom_unknown", ["phantom", "nope", "8", "-o", p("out.nrrd")], 1))
    # Usage errors: exit 2.
    ph = ["render", "--phantom", "noise", "--phantom-size", "8", "-o", out]
    for extra in (["--bogus"], ["--step"], ["--step", "abc"], ["--step", "0"],
                  ["--step", "1e999"], ["--size", "0x10"], ["--size", "10"],
                  ["--size", "10x"], ["--size", "99999x10"], ["-M", "0"], ["-M", "2.5"],
                  ["-n", "-1"], ["--threads", "x"], ["--method", "fast"],
                  ["--representative", "median"], ["--backend", "cuda"],
                  ["--isa", "neon"], ["--format", "jpg"], ["--background", "1,1,1"],
                  ["--background", "1,1,1,2"], ["--tf-domain", "5,1"],
                  ["--early-stop", "0"], ["--early-stop", "nan"], ["--zoom", "0"],
                  ["--fov", "180"], ["--turntable", "0"], ["--phantom-size", "1"],
                  ["--dims", "1,2"], ["--perspective=yes"], ["--azimuth", "--"],
                  ["--type", "uint8"], ["extra-operand"]):
        c.append(("usage " + " ".join(extra), ph + extra, 2))
    c.append(("usage no -o", ["render", "--phantom", "noise"], 2))
    c.append(("usage no input", ["render", "-o", out], 2))
    c.append(("usage -o extension", ["render", "--phantom", "noise", "-o", p("out.jpg")], 2))
    c.append(("usage turntable stdout", ph[:-2] + ["-o", "-", "--turntable", "2"], 2))
    c.append(("usage unknown command", ["frobnicate"], 2))
    c.append(("usage info option", ["info", "--bogus"], 2))
    c.append(("usage phantom size", ["phantom", "noise", "abc"], 2))
    c.append(("usage phantom size range", ["phantom", "noise", "5000"], 2))
    c.append(("usage phantom args", ["phantom", "noise"], 2))
    c.append(("usage tf option", ["tf", "--bogus"], 2))
    return c


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: make_corpus.py DIR")
    os.makedirs(sys.argv[1], exist_ok=True)
    write(sys.argv[1])
