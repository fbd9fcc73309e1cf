#!/usr/bin/env python3
"""The damaged-recording corpus: applies every variant of manifest.csv to a short clean recording
made by `rins-emu generate` and checks what `rins-emu run` does with it (docs/interfaces.md
section 1, docs/recording-format.md, docs/firmware.md "Latch reader", "Front end").

Usage: damage_corpus.py RINS_EMU SCENARIO MANIFEST WORKDIR [--keep]

Manifest columns: name, kind, offset, length, seed, value, expect, detect.
  kind            offset                 length                 seed / value
  clean           -                      -                      -
  truncate        bytes kept             -                      -
  flip            first byte             bytes in the range     seed: 3 bits flipped in the range
  zero            first byte             bytes zeroed           -
  dup_block       block index            blocks repeated        -
  swap_blocks     block index            blocks per run (runs [i, i+n) and [i+n, i+2n) swapped)
  drop_block      block index            blocks removed         -
  seq_shift       first frame index      -                      value: added to seq (mod 2^16) from there on
  fog_stuck       first frame index      frames                 FOG x held at its value at offset
  fog_saturate    first frame index      frames                 value: FOG x, y, z count
  encoder_jump    first frame index      frames                 value: added to enc_outer (2^-32 rev)
  piga_jump       first frame index      -                      value: added to PIGA x counter from there on
  frame_crc       first frame index      frames                 frame check words inverted
  hdr_u8/u16/u32/f64  header byte offset -                      value: written there (header CRC recomputed)
Frame and block edits recompute the frame check words and block CRCs, so only the firmware's own
rules can find them. expect: exit status of `rins-emu run` (0 clean, 2 bad input, 3 damaged input).
detect: text that must appear in the one-line warning (expect 3) or error (expect 2). For expect 3
the counter it names must also be non-zero in counters.json, and after a duplicated or swapped block
fewer than 1 % of the cycles may be invalid.
"""
import csv
import json
import os
import random
import shutil
import struct
import subprocess
import sys
import zlib

HEADER = 128
BLOCK_HEAD = 24
FRAME = 64
PER_BLOCK = 256
BLOCK = BLOCK_HEAD + FRAME * PER_BLOCK
DURATION_S = "30"
SEED = "11"

# Warning text -> counters.json (section, key[, sub]) that must be non-zero.
COUNTER_OF = {
    "damaged recording ranges": ("input", "recording_damage_ranges"),
    "missing frames": ("reader", "missing"),
    "fog_stuck_samples": ("front_end", "fog_stuck_samples"),
    "fog_implausible_samples": ("front_end", "fog_implausible_samples"),
    "encoder_implausible_samples": ("front_end", "encoder_implausible_samples"),
    "piga_overrange_samples": ("front_end", "piga_overrange_samples"),
}
for kind in ("bad_frame", "duplicate", "late", "forward_jump", "lag", "backward_jump", "stray", "overflow"):
    COUNTER_OF[kind] = ("reader_faults", kind, "count")


def frame_offsets(data):
    """Byte offsets of every frame, in file order (blocks back to back)."""
    out = []
    pos = HEADER
    while pos + BLOCK_HEAD <= len(data):
        count = struct.unpack_from("<H", data, pos + 16)[0]
        for j in range(count):
            out.append(pos + BLOCK_HEAD + FRAME * j)
        pos += BLOCK_HEAD + FRAME * count
    return out


def reseal(data, offs):
    """Recomputes the check word of every frame at offs and the CRC of every block."""
    for o in offs:
        struct.pack_into("<I", data, o + 60, zlib.crc32(bytes(data[o:o + 60])))
    pos = HEADER
    while pos + BLOCK_HEAD <= len(data):
        count = struct.unpack_from("<H", data, pos + 16)[0]
        end = pos + BLOCK_HEAD + FRAME * count
        crc = zlib.crc32(bytes(data[pos + BLOCK_HEAD:end]), zlib.crc32(bytes(data[pos:pos + 20])))
        struct.pack_into("<I", data, pos + 20, crc)
        pos = end


def apply(kind, off, n, seed, value, clean):
    d = bytearray(clean)
    if kind == "clean":
        return d
    if kind == "truncate":
        return d[:off]
    if kind == "flip":
        rng = random.Random(seed)
        for _ in range(3):
            b = off + rng.randrange(n)
            d[b] ^= 1 << rng.randrange(8)
        return d
    if kind == "zero":
        d[off:off + n] = bytes(min(n, len(d) - off))
        return d
    blk = lambda i: HEADER + i * BLOCK
    if kind == "dup_block":
        return d[:blk(off + n)] + d[blk(off):blk(off + n)] + d[blk(off + n):]
    if kind == "swap_blocks":
        return d[:blk(off)] + d[blk(off + n):blk(off + 2 * n)] + d[blk(off):blk(off + n)] + d[blk(off + 2 * n):]
    if kind == "drop_block":
        return d[:blk(off)] + d[blk(off + n):]
    if kind.startswith("hdr_"):
        fmt = {"hdr_u8": "<B", "hdr_u16": "<H", "hdr_u32": "<I", "hdr_f64": "<d"}[kind]
        struct.pack_into(fmt, d, off, float(value) if fmt == "<d" else int(value))
        struct.pack_into("<I", d, 124, zlib.crc32(bytes(d[:124])))
        return d
    offs = frame_offsets(d)
    touched = []
    if kind == "seq_shift":
        for o in offs[off:]:
            seq = (struct.unpack_from("<H", d, o + 2)[0] + int(value)) % 65536
            struct.pack_into("<H", d, o + 2, seq)
            struct.pack_into("<H", d, o + 56, seq)
        touched = offs[off:]
    elif kind == "fog_stuck":
        held = struct.unpack_from("<i", d, offs[off] + 4)[0]
        for o in offs[off:off + n]:
            struct.pack_into("<i", d, o + 4, held)
        touched = offs[off:off + n]
    elif kind == "fog_saturate":
        for o in offs[off:off + n]:
            struct.pack_into("<iii", d, o + 4, int(value), int(value), int(value))
        touched = offs[off:off + n]
    elif kind == "encoder_jump":
        for o in offs[off:off + n]:
            e = (struct.unpack_from("<I", d, o + 36)[0] + int(value)) % (1 << 32)
            struct.pack_into("<I", d, o + 36, e)
        touched = offs[off:off + n]
    elif kind == "piga_jump":
        for o in offs[off:]:
            c = (struct.unpack_from("<I", d, o + 24)[0] + int(value)) % (1 << 24)
            struct.pack_into("<I", d, o + 24, c)
        touched = offs[off:]
    elif kind == "frame_crc":
        for o in offs[off:off + n]:
            struct.pack_into("<I", d, o + 60, zlib.crc32(bytes(d[o:o + 60])) ^ 0xFFFFFFFF)
        reseal(d, [])  # block CRCs only: the frames stay bad
        return d
    else:
        raise SystemExit(f"unknown kind {kind}")
    reseal(d, touched)
    return d


def counter(c, path):
    v = c
    for k in path:
        v = v[k]
    return v


def main():
    emu, scenario, manifest, work = sys.argv[1:5]
    keep = "--keep" in sys.argv[5:]
    os.makedirs(work, exist_ok=True)
    clean_path = os.path.join(work, "clean.rec")
    subprocess.run([emu, "generate", "--scenario", scenario, "--out", clean_path, "--duration-s", DURATION_S,
                    "--seed", SEED, "--quiet"], check=True)
    clean = open(clean_path, "rb").read()
    rows = list(csv.DictReader(l for l in open(manifest) if not l.startswith("#")))
    fails = []
    kinds = set()
    for r in rows:
        name, kind = r["name"], r["kind"]
        kinds.add(kind)
        data = apply(kind, int(r["offset"] or 0), int(r["length"] or 0), int(r["seed"] or 0), r["value"] or "0", clean)
        path = os.path.join(work, name + ".rec")
        out = os.path.join(work, "out-" + name)
        with open(path, "wb") as f:
            f.write(data)
        p = subprocess.run([emu, "run", "--scenario", scenario, "--recording", path, "--out", out, "--duration-s",
                            DURATION_S, "--quiet"], capture_output=True, text=True)
        expect, detect = int(r["expect"]), r["detect"]
        msg = p.stderr.strip()
        line = f"{name}: exit {p.returncode}: {msg}"
        if p.returncode != expect:
            fails.append(f"{line} (expected exit {expect})")
        elif expect == 0 and msg:
            fails.append(f"{line} (expected no message)")
        elif expect in (2, 3):
            if len(msg.splitlines()) != 1 or detect not in msg or (expect == 2 and path not in msg):
                fails.append(f"{line} (expected one line naming the file and '{detect}')")
            if expect == 3:
                c = json.load(open(os.path.join(out, "counters.json")))
                if not c["input"]["damaged"] or counter(c, COUNTER_OF[detect]) == 0:
                    fails.append(f"{name}: counters.json: {COUNTER_OF[detect]} not counted")
                if kind in ("dup_block", "swap_blocks"):
                    inv, cyc = c["loop"]["invalid_cycles"], c["loop"]["cycles"]
                    if not inv < 0.01 * cyc:
                        fails.append(f"{name}: {inv} of {cyc} cycles invalid (>= 1 %)")
        print(line)
        if not keep:
            os.remove(path)
            shutil.rmtree(out, ignore_errors=True)
    print(f"{len(rows)} variants of {len(kinds)} kinds, {len(fails)} failures")
    for f in fails:
        print("FAIL", f)
    if len(rows) < 80:
        fails.append("fewer than 80 variants")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
