#!/usr/bin/env python3
"""Writes the committed seed corpora and dictionaries of the fuzz targets (docs/fuzzing.md).

    /usr/bin/python3 fuzz/make_seeds.py [--underfoot build/dev/underfoot]
        [--classifier-seeds build/fuzz/fuzz/fuzz_make_classifier_seeds] [--impact-pad-model FILE]
        [--targets fuzz_recipe,fuzz_recipe_lines,fuzz_recipe_model]   (only the seeds of these)

Every seed file this script writes is named seed-*; regression seeds (crash-*, regression-*) that
were added by hand are never touched. Seeds are small (each < 64 KiB): recordings are cut to a few
rows per trial, the impact-pad forest to its first trees.

The CLI makes the recordings (underfoot simulate ...) and the models (underfoot train ...); the
classifier files come from fuzz_make_classifier_seeds (no CLI command saves a bare classifier).
Training the impact-pad model takes about 2 minutes; pass --impact-pad-model to reuse a file.
The sample-frame streams, the recipe variations and the hand-written CSV lines are made here, and
so are the recipe runtime's line streams; its recipe models are trained by the CLI on a tiny
synthetic dataset of the recipe that fuzz_recipe_lines.cpp builds its model from.
"""
import argparse
import json
import pathlib
import re
import struct
import subprocess
import tempfile
import zlib

ROOT = pathlib.Path(__file__).resolve().parent.parent
CORPUS = ROOT / "fuzz" / "corpus"
MAX_SEED = 64 * 1024


def write_seed(target, name, data):
    if isinstance(data, str):
        data = data.encode()
    assert len(data) < MAX_SEED, (target, name, len(data))
    d = CORPUS / target
    d.mkdir(parents=True, exist_ok=True)
    (d / f"seed-{name}").write_bytes(data)


def clean(target):
    d = CORPUS / target
    if d.is_dir():
        for f in d.glob("seed-*"):
            f.unlink()


# ---------------------------------------------------------------- fuzz_sample_frames

def frame(seq, channels, samples):
    """One frame as src/core/include/underfoot/core/sample_frames.hpp describes it."""
    payload = b"".join(struct.pack("<h", v) for v in samples)
    head = bytes([0xA5, 0x5A, 0x01, channels, len(payload)]) + struct.pack("<I", seq & 0xFFFFFFFF)
    return head + payload + struct.pack("<I", zlib.crc32(head[2:] + payload))


def control(seed, limit_index, chunk_index, resets):
    """The three leading control bytes of fuzz_sample_frames."""
    return bytes([seed & 0xFF, (seed >> 8) & 0xFF, limit_index | (chunk_index << 2) | (0x10 if resets else 0)])


def rows(n, channels, base):
    return [(base + 37 * i) % 65536 - 32768 for i in range(n * channels)]


def sample_frames_seeds():
    t = "fuzz_sample_frames"
    clean(t)
    # Clean stream: consecutive sequence numbers, 2 channels, 4 rows per frame.
    s = b"".join(frame(4 * i, 2, rows(4, 2, i)) for i in range(5))
    write_seed(t, "clean", control(0x0101, 2, 1, False) + s)
    # Garbage between frames: stray sync bytes, an impossible header, a damaged checksum.
    bad_crc = bytearray(frame(20, 2, rows(4, 2, 9)))
    bad_crc[-1] ^= 0x40
    s = (b"\x00\x13garbage\xa5" + frame(0, 2, rows(4, 2, 1)) + b"\xa5\x5a\x02\x02\x08" + b"\xa5\xa5\x5a" +
         frame(8, 2, rows(4, 2, 2)) + bytes(bad_crc) + b"\xa5\x5a\x01\x00\x08" + frame(28, 2, rows(4, 2, 3)))
    write_seed(t, "garbage", control(0x2a17, 1, 2, True) + s)
    # A valid frame hidden inside a damaged one (its header promises a long payload).
    inner = frame(100, 1, rows(3, 1, 5))
    outer = bytearray(frame(90, 1, rows(40, 1, 6)))
    outer[12:12 + len(inner)] = inner
    write_seed(t, "hidden", control(0x0007, 3, 2, False) + bytes(outer) + frame(140, 1, rows(2, 1, 7)))
    # Largest frames, a sequence wrapping past 2^32, a gap, a repeat and a late frame.
    big = [frame(0xFFFFFFF0, 16, rows(7, 16, 11)), frame(0xFFFFFFF7, 16, rows(7, 16, 12)),
           frame(0x00000010, 16, rows(7, 16, 13)), frame(0x00000010, 16, rows(7, 16, 14)),
           frame(0x00000001, 16, rows(7, 16, 15)), frame(0x00000017, 8, rows(15, 8, 16))]
    write_seed(t, "wrap-gap-repeat-late", control(0x9e37, 3, 3, False) + b"".join(big))
    # Text lines of the foot-force protocol with CRLF, an overlong line, and a frame between them.
    text = (b"512,300\r\n7,1,2\n\n" + b"9" * 230 + b"\n3,4\r\n" + frame(5, 3, rows(2, 3, 8)) + b"\n1023,0\nunterminated")
    write_seed(t, "lines", control(0x0042, 1, 1, False) + text)
    write_seed(t, "lines-resets", control(0x0043, 0, 2, True) + text)
    # A frame cut off at the end (stays pending), fed byte by byte.
    cut = frame(7, 4, rows(5, 4, 9))
    write_seed(t, "cut-bytewise", control(0x0003, 2, 0, False) + frame(2, 4, rows(5, 4, 3)) + cut[:-6])


# ---------------------------------------------------------------- fuzz_recipe

def recipe_seeds():
    t = "fuzz_recipe"
    clean(t)
    recipes = {p.stem: p.read_text() for p in sorted((ROOT / "recipes").glob("*.toml"))}
    for name, text in recipes.items():
        write_seed(t, f"{name}.toml", text)
    # The variations are of the recipes' bodies: a sealed recipe whose body changed stops at the seal
    # check, so the seal line and the `sealed` key go (the shipped recipes above keep theirs).
    def unsealed(text):
        return "".join(l for l in text.splitlines(keepends=True)
                       if not l.startswith(("# underfoot-checksum:", "sealed =")))
    hapmat = unsealed(recipes["hapmat"])
    boreal = unsealed(recipes["borealtc"])
    # Variations: other model types, smoothing, label sources, clock methods, fixed rates.
    models = {
        "knn": 'type = "knn"\nk = 5\nstandardize = false\n',
        "svm": 'type = "svm"\nC = 10.0\ngamma = 0.01\n',
        "mlp": 'type = "mlp"\nhidden = [16, 8]\ndropout = 0.1\nepochs = 3\nbatch_size = 8\nseed = 2\n',
        "logistic": 'type = "logistic_regression"\nC = 1.5\nmax_iter = 100\n',
        "tree": 'type = "decision_tree"\nmax_depth = 4\nmax_bins = 32\n',
        "xgboost": 'type = "xgboost"\nnum_rounds = 3\nmax_depth = 2\neta = 0.5\ntree_method = "exact"\n',
        "nb": 'type = "gaussian_nb"\nvar_smoothing = 1e-6\n',
    }
    model_re = re.compile(r"\[model\]\n(?:[^\[]*?\n)\n", re.S)
    for name, body in models.items():
        text, n = model_re.subn("[model]\n" + body + "\n", hapmat, count=1)
        assert n == 1, name
        write_seed(t, f"hapmat-{name}.toml", text)
    write_seed(t, "hapmat-ema-hold.toml",
               hapmat.replace('type = "none"', 'type = "ema"\nalpha = 0.3').replace('method = "linear"', 'method = "hold"')
               .replace('rate_hz = "measure"', "rate_hz = 100.0").replace("log = true", 'log = false\nwindow = "hann"'))
    write_seed(t, "borealtc-column-skip.toml",
               boreal.replace('label = "folder"', 'label = "column"\nlabel_column = "terrain"')
               .replace('missing_streams = "fallback"', 'missing_streams = "skip"\nprotocols = ["b", "a"]'))
    # Strides and contacts ([segments]) on the derived magnitude, with descriptor curves.
    windows = "[windows]\nlength_s = 1.0\nhop_s = 0.25\n"
    assert windows in hapmat
    curves = '[[features]]\nchannels = ["accel", "accel_z"]\ncurves = ["rms", "mav", "var", "wl", "var_centred"]\n' \
             'window_s = 0.2\npoints = 8\n'
    nfft = hapmat.replace("nfft = 128", "nfft = 512")
    write_seed(t, "hapmat-strides.toml", nfft.replace(windows, '[segments]\ntype = "strides"\nchannel = "accel"\n'
                                                      'on = 0.5\noff = 0.2\nmin_s = 0.3\nmax_s = 3.0\nwarmup = 1\n'
                                                      'steady_tolerance = 0.5\n' + curves))
    write_seed(t, "hapmat-contacts.toml", nfft.replace(windows, '[segments]\ntype = "contacts"\nchannel = "accel"\n'
                                                       'on = 0.5\noff = 0.2\nmin_s = 0.05\nmax_s = 2.0\n'
                                                       'margin_s = 0.25\n' + curves))
    # Refused recipes (each stops at a different check).
    write_seed(t, "bad-unknown-key.toml", hapmat.replace("[windows]", "[windows]\nstride_s = 0.5"))
    write_seed(t, "bad-window.toml", hapmat.replace("length_s = 1.0", "length_s = 1.005"))
    write_seed(t, "bad-expression.toml", hapmat.replace('accel = "sqrt(', 'accel = "sqrt(('))
    write_seed(t, "bad-toml.toml", hapmat[: len(hapmat) // 2] + "\n[[features]\n")
    # Expressions alone (an input starting with '=').
    for i, e in enumerate(["a + b * c", "-(curL / max(abs(velL), 0.05))", "sqrt(a * a + b * b) - min(c, 2.5e-3)",
                           "(a - -b) / (c - c)", "((a + 1) * (b - 2)) / -3.5e2", "max(a, min(b, max(c, velL)))",
                           "abs(sqrt(-1))", "((a)", "unknown + 1", "min(a)", "1e400"]):
        write_seed(t, f"expression-{i}", "=" + e)


def recipe_dictionary():
    keys = set()
    for p in (ROOT / "recipes").glob("*.toml"):
        for line in p.read_text().splitlines():
            m = re.match(r"\s*(\[\[?[A-Za-z_.]+\]\]?|[A-Za-z_]+)\s*(=|$)", line)
            if m:
                keys.add(m.group(1))
    keys |= {"type", "k", "standardize", "C", "gamma", "hidden", "dropout", "learning_rate", "alpha", "batch_size",
             "epochs", "max_iter", "max_bins", "num_rounds", "eta", "subsample", "colsample", "min_child_weight",
             "lambda", "nthread", "tree_method", "var_smoothing", "window", "protocols", "label_column", "[segments]",
             "channel", "on", "off", "min_s", "max_s", "warmup", "steady_tolerance", "margin_s", "curves", "window_s",
             "points"}
    words = {'"measure"', '"linear"', '"hold"', '"hann"', '"none"', '"ema"', '"hmm"', '"fallback"', '"skip"', '"folder"',
             '"file_name"', '"column"', '"{run}"', '"{class}"', '"a"', '"b"', '"windows"', '"strides"', '"contacts"',
             '"rms"', '"mav"', '"var"', '"wl"', '"var_centred"', "true", "false", "sqrt(", "abs(", "min(",
             "max(", "1e308", "-0.0", "nan", "inf"}
    return sorted(keys) + sorted(words)


# ---------------------------------------------------------------- fuzz_foot_force_csv

FF_MODES = {"foot_force_csv": 0, "stream_lines": 1, "numeric_csv": 2, "impact_pad_csv": 3, "impact_pad_lines": 4,
            "wheel_energy_csv": 5, "wheel_energy_lines": 6}


def ff_byte(mode, variant=0):
    return bytes([FF_MODES[mode] + 7 * variant])


def trial_heads(csv_text, per_trial):
    """The header and the first rows of every trial (times stay contiguous)."""
    lines = csv_text.splitlines()
    out, count, key = [lines[0]], 0, None
    for line in lines[1:]:
        k = tuple(line.split(",")[3:5])
        if k != key:
            key, count = k, 0
        if count < per_trial:
            out.append(line)
        count += 1
    return "\n".join(out) + "\n"


def impact_pad_excerpt(csv_text, until_s, fast_every):
    out, fast = [], 0
    for line in csv_text.splitlines():
        if line.startswith("#") or line.startswith("clock"):
            out.append(line)
            continue
        fields = line.split(",")
        if float(fields[1]) >= until_s:
            break
        if fields[0] == "f":
            fast += 1
            if fast % fast_every:
                continue
        out.append(line)
    return "\n".join(out) + "\n"


def wheel_energy_excerpt(csv_text, frames_from, count):
    lines = csv_text.splitlines()
    head = [l for l in lines if l.startswith("#")][:2] + [l for l in lines if l.startswith("time_s")]
    body = [l for l in lines if not l.startswith("#") and not l.startswith("time_s")]
    return head + body[frames_from:frames_from + count]


def csv_seeds(ff_csv, ip_csv, we_csv):
    t = "fuzz_foot_force_csv"
    clean(t)
    ff = trial_heads(ff_csv, 6)
    write_seed(t, "foot-force", ff_byte("foot_force_csv") + ff.encode())
    crlf = "# a comment\r\n\r\n" + ff.replace("\n", "\r\n")
    write_seed(t, "foot-force-crlf", ff_byte("foot_force_csv") + crlf.encode())
    fast = "time_s,left,right,label,trial\n" + "".join(
        f"{i / 100:.3f},{(i * 97) % 4096},{(i * 31) % 4096},{'wood' if i < 8 else 'foam'},{i // 8}\n" for i in range(16))
    write_seed(t, "foot-force-100hz", ff_byte("foot_force_csv", 1) + fast.encode())
    write_seed(t, "foot-force-gap", ff_byte("foot_force_csv") +
               b"time_s,left,right,label,trial\n0.000,1,2,a,0\n0.050,3,4,a,0\n0.200,5,6,a,0\n")
    write_seed(t, "stream-lines", ff_byte("stream_lines") + b"512,300\n 3 , 1023\r\n7,512,300\nabc\n1024,0\n-1,5\n"
               b"4294967295,1,2\n4294967296,1,2\n1,2,3,4\n\n,\n")
    write_seed(t, "stream-lines-65535", ff_byte("stream_lines", 3) + b"65535,0\n65536,1\n+5,6\n0x10,2\n")
    table = "time,accel_x,accel_y,accel_z,gyro_x,gyro_y,gyro_z\n" + "".join(
        f"{i * 0.01:.2f},{0.1 * i:.3f},-{0.02 * i:.4f},9.81,1e-3,-0,{i}\n" for i in range(6))
    write_seed(t, "numeric", ff_byte("numeric_csv") + table.encode())
    write_seed(t, "numeric-bom-crlf-time", ff_byte("numeric_csv", 1) + b"\xef\xbb\xbf" + table.replace("\n", "\r\n").encode() + b"\r\n")
    write_seed(t, "numeric-required", ff_byte("numeric_csv", 2) + b" time ,\taccel_x\n1, 2\n+3,4e2\n\n")
    write_seed(t, "numeric-bad", ff_byte("numeric_csv") + b"a,b,a\n1,2,3\n")
    ip = impact_pad_excerpt(ip_csv, 0.08, 120)
    write_seed(t, "impact-pad", ff_byte("impact_pad_csv") + ip.encode())
    ip_lines = ip + "f,1e9,0.5,0.5\ns,nan,1\n#reset\n" + "\n".join(ip.splitlines()[-3:]) + "\nx,1,2\n  \n"
    write_seed(t, "impact-pad-lines", ff_byte("impact_pad_lines") + ip_lines.encode())
    we = wheel_energy_excerpt(we_csv, 1470, 12)
    we_text = "\n".join(we[:8] + ["!identify artificial_grass"] + we[8:] + ["!identify-end"]) + "\n"
    write_seed(t, "wheel-energy", ff_byte("wheel_energy_csv") + we_text.encode())
    no_truth = "\n".join(",".join(l.split(",")[:12]) for l in we if not l.startswith("#")) + "\n!identify-cancel\n"
    write_seed(t, "wheel-energy-no-truth", ff_byte("wheel_energy_csv") + no_truth.encode())
    we_bad = we_text + "!identify\n!identify two words\n!identify-end now\n!jump\ntime_s,current_0\n1,2,3\n0,0,0,0,0,0,0,0,0,0,0,0,-1\n"
    write_seed(t, "wheel-energy-lines", ff_byte("wheel_energy_lines") + we_bad.encode())
    # Headers that name a column twice (refused, naming the column: docs/formats.md "Bounds").
    write_seed(t, "foot-force-duplicate-header", ff_byte("foot_force_csv") + b"time_s,left,left,label,trial\n0,1,2,a,0\n")
    write_seed(t, "impact-pad-duplicate-header", ff_byte("impact_pad_lines") + b"# c\nclock,time_s, time_s\nclock,time_s,values\nf,0,0,0\n")
    write_seed(t, "wheel-energy-duplicate-header", ff_byte("wheel_energy_lines") +
               (WE_HEADER.replace("speed_1", "speed_0") + "\n" + WE_HEADER + "\n").encode())


WE_HEADER = "time_s,current_0,current_1,current_2,speed_0,speed_1,speed_2,setpoint_0,setpoint_1,setpoint_2,set_vx,set_vy"


def csv_dictionary():
    return ["time_s,left,right,label,trial", "clock,time_s,values", "s,", "f,", "#", "!identify ", "!identify-end",
            "!identify-cancel", "-1", "undefined", "nan", "inf", "1e308", "-0", "+", "\r\n", "\xef\xbb\xbf",
            "time_s,current_0,current_1,current_2,speed_0,speed_1,speed_2,setpoint_0,setpoint_1,setpoint_2,set_vx,set_vy",
            ",surface", "4294967295", "1023", "65535"]


# ---------------------------------------------------------------- fuzz_model_file

KINDS = ["foot_force", "impact_pad", "wheel_energy", "surface_db", "classifier"]


def envelope(kind, payload):
    body = payload.encode() if isinstance(payload, str) else payload
    return f"UNDERFOOT-MODEL 1 {kind} {len(body)} {zlib.crc32(body):08x}\n".encode() + body


def split_model(image):
    header, _, body = image.partition(b"\n")
    magic, version, kind, size, crc = header.decode().split()
    assert magic == "UNDERFOOT-MODEL" and int(size) == len(body)
    # The CLI's CRC (io::Crc32) is zlib's: the envelopes made here are valid too.
    assert int(crc, 16) == zlib.crc32(body), "io::Crc32 differs from zlib.crc32"
    return kind, body


def dump(obj):
    """As nlohmann::json::dump(1) lays it out closely enough (sorted keys, one-space indent)."""
    return json.dumps(obj, indent=1, sort_keys=True)


def model_seed(name, kind, payload):
    t = "fuzz_model_file"
    k = KINDS.index(kind)
    body = payload.encode() if isinstance(payload, str) else payload
    write_seed(t, f"{name}.file", bytes([2 * k]) + envelope(kind, body))
    write_seed(t, f"{name}.payload", bytes([2 * k + 1]) + body)


def shrink_forest(classifier, trees):
    """The first `trees` trees of a flat forest payload (children indices are absolute)."""
    c = dict(classifier)
    roots = c["tree_roots"]
    end = roots[trees] if trees < len(roots) else len(c["left"])
    for key in ("feature", "left", "right", "threshold", "value"):
        c[key] = c[key][:end]
    c["tree_roots"] = roots[:trees]
    c["params"] = dict(c["params"], num_trees=trees)
    return c


def model_seeds(files):
    t = "fuzz_model_file"
    clean(t)
    keys = set()
    for name, path in files.items():
        kind, body = split_model(path.read_bytes())
        payload = json.loads(body)
        collect_keys(payload, keys)
        if kind == "impact_pad":
            small = dict(payload, training=dict(payload["training"], source="simulated"))
            for trees in (1, 2):
                small["classifier"] = shrink_forest(payload["classifier"], trees)
                model_seed(f"{name}-{trees}tree", kind, dump(small))
            model_seed("classifier-impact-pad-forest", "classifier", dump(shrink_forest(payload["classifier"], 1)))
            continue
        model_seed(name, kind, body)
        if kind == "wheel_energy":
            model_seed("surface-db", "surface_db", dump(payload["database"]))
            one = {"surfaces": [dict(payload["database"]["surfaces"][0], source="identified", directions_deg=[0.0, 40.0])]}
            model_seed("surface-db-identified", "surface_db", dump(one))
            model_seed("classifier-wheel-energy-detector", "classifier", dump(payload["detector"]["classifier"]))
    # Damaged envelopes (refused before the JSON): wrong magic, version, size, checksum, kind.
    ff = files["foot-force-small"].read_bytes()
    _, body = split_model(ff)
    for name, image in {
        "bad-magic": b"UNDERFOOT-MODAL" + ff[15:],
        "bad-version": ff.replace(b"MODEL 1 ", b"MODEL 2 ", 1),
        "bad-size": ff.replace(str(len(body)).encode(), str(len(body) + 1).encode(), 1),
        "bad-crc": ff[:-3] + b"]}\n",
        "truncated": ff[: len(ff) // 2],
    }.items():
        write_seed(t, name, bytes([0]) + image)
    model_seed("not-json", "foot_force", b'{"classes": [')
    return sorted(keys)


# ---------------------------------------------------------------- fuzz_recipe_lines, fuzz_recipe_model

def lines_fuzz_recipe():
    """The recipe the lines target builds its model from (the R"toml(...)toml" literal in its source)."""
    src = (ROOT / "fuzz" / "fuzz_recipe_lines.cpp").read_text()
    return re.search(r'R"toml\((.*?)\)toml"', src, re.S).group(1)


def recipe_lines_seeds():
    """Config byte (docs/fuzzing.md) + the bytes of a link: stream w is `time,c,v` in seconds at 10 Hz,
    stream i `t,ax,ay,` in milliseconds at 40 Hz (a trailing delimiter); with an input per stream a
    line starting with '|' is stream i's; 0x04 is a disconnect."""
    t = "fuzz_recipe_lines"
    clean(t)

    def w(k, c=0.5, v=0.25):
        return f"{k / 10:g},{c + 0.01 * (k % 7):g},{v:g}"

    def i(k):
        return f"{25 * k},{0.1 * (k % 5):g},{-0.2 + 0.03 * (k % 3):g},"

    def own(wk, ik):
        """Lines of both streams in time order, as one input per stream ('|' = stream i)."""
        items = sorted([(k / 10, 0, w(k)) for k in wk] + [(25 * k / 1000, 1, "|" + i(k)) for k in ik])
        return "".join(x[2] + "\n" for x in items)

    def shared(wk, ik):
        items = sorted([(k / 10, 0, "w," + w(k)) for k in wk] + [(25 * k / 1000, 1, "i," + i(k)) for k in ik])
        return "".join(x[2] + "\n" for x in items)

    clean_own = "time,c,v\n|t,ax,ay,\n" + own(range(40), range(160))
    write_seed(t, "own-clean", bytes([0x00]) + clean_own.encode())
    write_seed(t, "shared-clean", bytes([0x01]) + ("w,time,c,v\ni,t,ax,ay,\n" + shared(range(40), range(160))).encode())
    # No header lines, columns by name in another order, the imu never coming (no input: ended).
    write_seed(t, "own-no-header", bytes([0x00]) + own(range(30), range(120)).encode())
    write_seed(t, "own-permuted-header", bytes([0x02]) + ("v,c,time\n|ay,t,ax,\n" + "".join(
        f"0.25,{0.5 + 0.01 * k:g},{k / 10:g}\n" for k in range(30))).encode())
    write_seed(t, "own-no-imu-input", bytes([0x20]) + ("time,c,v\n" + own(range(30), []) + "|0,1,2,\n").encode())
    # The imu silent for 3 s (timeout 0.2 s) and back; bursts of one stream ahead of the other.
    write_seed(t, "shared-silence", bytes([0x03]) + shared(range(60), [k for k in range(240) if not 40 <= k < 160]).encode())
    burst = "".join("w," + w(k) + "\n" for k in range(0, 20)) + "".join("i," + i(k) + "\n" for k in range(0, 80)) + \
        shared(range(20, 40), range(80, 160))
    write_seed(t, "shared-bursts", bytes([0x01]) + burst.encode())
    # Bad lines of every kind, times repeated, going back, jumping (a clock reset), a disconnect.
    bad = ("w,time,c,v\n" + "w,0,1,2\nw,0.1,1,2\nw,0.1,3,4\nw,0.05,1,2\nw,0.2,nan,1\nw,inf,1,2\nw,0.3,1\nw,0.3,1,2,3\n"
           "w,0.4,x,1\nw,0.4,,1\nw,0.5,1e400,1\ngps,1,2,3\nw\n,\n# comment\n\r\n" + "i,0,1,2,\ni,25,1,2\ni,50,-Infinity,2,\n"
           + shared(range(6, 30), range(40, 120)) + "w,1000,1,2\n" + "".join(f"w,{1000 + k / 10:g},1,2\n" for k in range(1, 20)))
    write_seed(t, "shared-bad-lines", bytes([0x01]) + bad.encode() + b"w,2000.1,\x00\xff,1\n" + b"w,2000.2,1,2\x04w,2000.3,1,2\n")
    write_seed(t, "own-jumps", bytes([0x08 | 0x04]) + ("time,c,v\n" + own(range(20), range(80)) + "".join(
        f"{5 + k / 10:g},1,2\n" for k in range(20)) + "|0,1,1,\n|100,1,1,\n").encode())
    write_seed(t, "own-crlf-late-header", bytes([0x18]) + (own(range(10), range(40)).replace("\n", "\r\n") +
                                                          "time,c,v\n|t,ax,ay,\n" + own(range(10, 30), range(40, 120))).encode())


def recipe_lines_dictionary():
    return ["w,", "i,", "|", "time", "t", "c", "v", "ax", "ay", "time,c,v", "t,ax,ay,", ",", "\r\n", "#", "nan", "inf",
            "-Infinity", "NaN", "1e308", "1e400", "-0", "4.9e-324", "e-", "0.1", "25", "1000", b"\x04"]


def recipe_model_seeds(u, tmp):
    """Recipe models trained by the CLI on a tiny synthetic dataset of the lines target's recipe."""
    t = "fuzz_recipe_model"
    clean(t)
    recipe = tmp / "tiny.toml"
    recipe.write_text(lines_fuzz_recipe())
    data = tmp / "tiny"
    for ci, cls in enumerate(["flat", "rough", "soft"]):
        (data / cls).mkdir(parents=True)
        for run_id in range(3):
            rows = ["time,c,v"] + [f"{k / 10:.1f},{0.4 * ci + 0.05 * ((k * (run_id + 3)) % 7):.4f},{1 + 0.2 * ci:.2f}" for k in range(60)]
            (data / cls / f"w_{run_id:02}.csv").write_text("\n".join(rows) + "\n")
            if run_id < 2:
                rows = ["t,ax,ay,"] + [f"{25 * k},{0.3 * ci + 0.02 * (k % 5):.3f},{-0.1 * ci + 0.01 * (k % 3):.3f},"
                                       for k in range(240)]
                (data / cls / f"i_{run_id:02}.csv").write_text("\n".join(rows) + "\n")
    keys = set()
    for name, extra in {"gaussian-nb": ["--model", "gaussian_nb"],
                        "decision-tree-full": ["--model", "decision_tree", "--view", "full"],
                        "logistic-required": ["--model", "logistic_regression", "--view", "required"]}.items():
        path = tmp / f"{name}.model"
        # Relative paths (the model records them): the seeds do not depend on the temporary folder.
        subprocess.run([str(pathlib.Path(u).resolve()), "-q", "train", "--recipe", recipe.name, "--data", data.name, "-o",
                        path.name, *extra], check=True, stdout=subprocess.DEVNULL, cwd=tmp)
        image = path.read_bytes()
        kind, body = split_model(image)
        assert kind == "recipe_model"
        collect_keys(json.loads(body), keys)
        write_seed(t, f"{name}.file", bytes([0]) + image)
        write_seed(t, f"{name}.payload", bytes([1]) + body)
    image = (tmp / "gaussian-nb.model").read_bytes()
    _, body = split_model(image)
    write_seed(t, "bad-crc", bytes([0]) + image[:-3] + b"]}\n")
    write_seed(t, "truncated", bytes([0]) + image[: len(image) // 2])
    write_seed(t, "other-kind", bytes([0]) + envelope("classifier", body))
    write_seed(t, "not-json", bytes([1]) + b'{"recipe_model_version": 1, "recipe_text": "')
    return sorted(keys)


def collect_keys(obj, keys):
    if isinstance(obj, dict):
        for k, v in obj.items():
            keys.add(k)
            collect_keys(v, keys)
    elif isinstance(obj, list):
        for v in obj:
            collect_keys(v, keys)


def write_dictionary(target, entries):
    lines = [f"# {target}: tokens for libFuzzer's -dict (written by fuzz/make_seeds.py)"]
    for e in entries:
        raw = e.encode("latin-1") if isinstance(e, str) else e
        escaped = "".join(chr(b) if 0x20 <= b < 0x7F and b not in (0x22, 0x5C) else f"\\x{b:02x}" for b in raw)
        lines.append(f'"{escaped}"')
    (ROOT / "fuzz" / f"{target}.dict").write_text("\n".join(lines) + "\n")


def run(*args):
    subprocess.run([str(a) for a in args], check=True, stdout=subprocess.DEVNULL)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--underfoot", default=str(ROOT / "build/dev/underfoot"))
    ap.add_argument("--classifier-seeds", default=str(ROOT / "build/fuzz/fuzz/fuzz_make_classifier_seeds"))
    ap.add_argument("--impact-pad-model", help="an impact_pad model file to reuse (else trained with --quick)")
    ap.add_argument("--targets", default="all",
                    help="comma list of targets whose seeds to write (default all); e.g. fuzz_recipe_lines,fuzz_recipe_model")
    args = ap.parse_args()
    u = args.underfoot
    wanted = set(args.targets.split(","))
    if wanted != {"all"}:
        if "fuzz_recipe" in wanted:
            recipe_seeds()
            write_dictionary("fuzz_recipe", recipe_dictionary())
        if "fuzz_recipe_lines" in wanted:
            recipe_lines_seeds()
            write_dictionary("fuzz_recipe_lines", recipe_lines_dictionary())
        if "fuzz_recipe_model" in wanted:
            with tempfile.TemporaryDirectory() as tmp:
                keys = recipe_model_seeds(u, pathlib.Path(tmp))
            write_dictionary("fuzz_recipe_model", [f'"{k}"' for k in keys] + ["UNDERFOOT-MODEL 1 recipe_model ", "null",
                                                                               "true", "false", "1e308", "-1", "[]", "{}"])
        unknown = wanted - {"fuzz_recipe", "fuzz_recipe_lines", "fuzz_recipe_model"}
        if unknown:
            ap.error(f"--targets: only the recipe targets can be chosen alone, not {', '.join(sorted(unknown))}")
        return
    sample_frames_seeds()
    write_dictionary("fuzz_sample_frames", [b"\xa5\x5a\x01", b"\xa5\x5a", b"\xa5", b"\r\n", b"\xff\xff\xff\xff"])
    recipe_seeds()
    write_dictionary("fuzz_recipe", recipe_dictionary())
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        run(u, "-q", "simulate", "foot_force", "-o", tmp / "ff.csv", "--train-strides", "6", "--test-strides", "3")
        run(u, "-q", "simulate", "impact_pad", "-o", tmp / "ip.csv", "--terrains", "gravel,rug", "--impacts", "1")
        run(u, "-q", "simulate", "wheel_energy", "-o", tmp / "we.csv")
        csv_seeds((tmp / "ff.csv").read_text(), (tmp / "ip.csv").read_text(), (tmp / "we.csv").read_text())
        write_dictionary("fuzz_foot_force_csv", csv_dictionary())
        models = {
            "foot-force-small": ["--max-strides", "3", "--descriptor", "rms", "--points", "4", "--feet", "left"],
            "foot-force-fused": ["--max-strides", "4", "--points", "6", "--segmentation", "fixed", "--quantise-8bit",
                                 "--stride-samples", "40"],
            "foot-force-right": ["--max-strides", "2", "--descriptor", "wl", "--points", "3", "--feet", "right",
                                 "--window", "20", "--warmup-strides", "1"],
        }
        files = {}
        for name, extra in models.items():
            files[name] = tmp / f"{name}.model"
            run(u, "-q", "train", "--setup", "foot_force", "-i", tmp / "ff.csv", "-o", files[name], *extra)
        files["wheel-energy"] = tmp / "we.model"
        run(u, "-q", "train", "--setup", "wheel_energy", "--quick", "-o", files["wheel-energy"])
        if args.impact_pad_model:
            files["impact-pad"] = pathlib.Path(args.impact_pad_model)
        else:
            files["impact-pad"] = tmp / "ip.model"
            run(u, "-q", "train", "--setup", "impact_pad", "--quick", "-o", files["impact-pad"])
        run(args.classifier_seeds, tmp / "classifiers")
        for p in sorted((tmp / "classifiers").glob("*.model")):
            files[p.stem.replace("_", "-")] = p
        keys = model_seeds(files)
        write_dictionary("fuzz_model_file", [f'"{k}"' for k in keys] + KINDS + ["UNDERFOOT-MODEL 1 ", "null", "true",
                                                                                 "false", "1e308", "-1", "[]", "{}"])
        recipe_lines_seeds()
        write_dictionary("fuzz_recipe_lines", recipe_lines_dictionary())
        keys = recipe_model_seeds(u, tmp)
        write_dictionary("fuzz_recipe_model", [f'"{k}"' for k in keys] + ["UNDERFOOT-MODEL 1 recipe_model ", "null", "true",
                                                                           "false", "1e308", "-1", "[]", "{}"])
    for d in sorted(CORPUS.iterdir()):
        files = list(d.iterdir())
        print(f"{d.name}: {len(files)} seeds, largest {max(f.stat().st_size for f in files)} bytes")


if __name__ == "__main__":
    main()
