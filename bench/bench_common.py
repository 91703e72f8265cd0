"""Shared by the side-by-side benchmark scripts (compare_impact_pad.py, compare_wheel_energy.py,
compare_skin_vibration.py): driver calls, latency statistics, machine description, ratios and the
end of a run (result JSON, table, load warning, exit status).

Run the scripts with Debian's /usr/bin/python3; they import this module from their own folder.
"""
import json
import math
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import zlib

import numpy as np


class InputError(Exception):
    """Bad input or a failing driver: the scripts exit with status 2."""


def Log(msg):
    print(msg, file=sys.stderr, flush=True)


def RunDriver(driver, args):
    """Runs a C++ bench driver and returns its JSON output; InputError if it fails or prints no JSON."""
    cmd = [str(driver)] + [str(a) for a in args]
    Log("  " + " ".join(cmd))
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise InputError(f"{driver} failed ({p.returncode}): {p.stderr.strip()[-2000:]}")
    try:
        return json.loads(p.stdout)
    except json.JSONDecodeError as e:
        raise InputError(f"{driver} {args[0] if args else ''}: output is not JSON ({e})")


def ReadModelFile(path, kind="recipe_model"):
    """The JSON payload of an Underfoot model file (docs/formats.md, "Model file"), envelope checked
    (magic, kind, size, CRC-32); ValueError naming the file otherwise."""
    raw = pathlib.Path(path).read_bytes()
    nl = raw.index(b"\n")
    magic, _version, got_kind, size, crc = raw[:nl].decode().split(" ")
    payload = raw[nl + 1:nl + 1 + int(size)]
    if magic != "UNDERFOOT-MODEL" or got_kind != kind or len(payload) != int(size):
        raise ValueError(f"{path}: not a {kind} file ({raw[:nl]!r})")
    if f"{zlib.crc32(payload):08x}" != crc:
        raise ValueError(f"{path}: checksum mismatch")
    return json.loads(payload)


def LatencyStats(ns):
    """Per-call latencies in ns -> median, p99, mean and min in us, and the call count."""
    ns = np.sort(np.asarray(ns, dtype=np.float64))
    return {"median_us": float(np.median(ns)) * 1e-3, "p99_us": float(ns[math.ceil(0.99 * ns.size) - 1]) * 1e-3,
            "mean_us": float(ns.mean()) * 1e-3, "min_us": float(ns[0]) * 1e-3, "calls": int(ns.size)}


def Machine(**versions):
    """CPU count and model, platform, Python and numpy, plus the peer libraries' versions given."""
    cpu = ""
    try:
        cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "")
    except OSError:
        pass
    return {"nproc": len(os.sched_getaffinity(0)), "cpu_model": cpu, "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__, **versions}


def Ratio(peer, ours, what):
    """peer / ours (how many times Underfoot is faster), with what was divided."""
    return {"value": peer / ours if ours > 0 else math.inf, "what": what}


def FinishRun(result, out, print_table, load_start, load_end):
    """Writes the result JSON, prints the table, warns when the machine was busy; returns the exit
    status (1 when a check failed: result["problems"] is not empty)."""
    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print_table(result)
    print(f"wrote {out} ({result['wall_s']:.1f} s)")
    nproc = result["machine"]["nproc"]
    if max(load_start[0], load_end[0]) > nproc:
        print(f"WARNING: load average {load_start[0]:.1f} at the start, {load_end[0]:.1f} at the end on {nproc} CPUs: "
              "the machine was busy, timings are not representative")
    for msg in result["problems"]:
        Log("check failed: " + msg)
    return 1 if result["problems"] else 0


def AddSizeArgs(parser, full, smoke):
    """--smoke and one option per size of the run (--name-with-dashes), defaulting to full or smoke."""
    parser.add_argument("--smoke", action="store_true", help="small run for CI (< 30 s): "
                        + ", ".join(f"{k}={v}" for k, v in smoke.items()))
    for k, v in full.items():
        parser.add_argument("--" + k.replace("_", "-"), type=type(v), help=f"default {v} (smoke {smoke[k]})")


def ResolveRun(args, full, smoke, name, root):
    """Fills the sizes not given (smoke or full), the output path (bench/results/<name>.json, or a
    temporary file for --smoke) and returns the path of build/bench/underfoot_<name>_bench_driver,
    or None (logged) if it is not built."""
    for k, v in (smoke if args.smoke else full).items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if args.out is None:
        args.out = (str(pathlib.Path(tempfile.gettempdir()) / f"{name}_smoke.json") if args.smoke else
                    str(pathlib.Path(root) / "bench" / "results" / f"{name}.json"))
    driver = pathlib.Path(args.build_dir) / "bench" / f"underfoot_{name}_bench_driver"
    if not driver.is_file():
        Log(f"error: {driver} not found (cmake --build <build-dir> --target underfoot_{name}_bench_driver)")
        return None
    return driver


def WorkDir(keep_data, name):
    """The folder of the driver's files: keep_data if given (kept), else a temporary one. Returns
    (context to clean up, path)."""
    ctx = tempfile.TemporaryDirectory(prefix=f"{name}_bench_")
    work = pathlib.Path(keep_data) if keep_data else pathlib.Path(ctx.name)
    work.mkdir(parents=True, exist_ok=True)
    return ctx, work
