"""Kill a run anywhere, again and again: SIGKILL at seeded random moments, resume, same files.

Runs ``python -m jaxarrival.optimize [overrides]`` once uninterrupted (recording when each
checkpoint appeared), then again in a second run directory, SIGKILLed ``--kills`` times at
seeded random moments spread over the whole uninterrupted timeline (start-up and compilation,
the search, the float64 re-evaluation, the final writing; from three kills on, one of them in
the re-evaluation and one in the writing, a few per cent of a long run that a uniform draw would
miss) and resumed with ``resume=`` after each kill. After every kill each file of the run directory must parse completely and no temporary
file may look like a result; at the end result.json (less its wall-clock keys and
``config.resume``), convergence.csv, trajectory.csv, observers.csv, config.json and every array
of checkpoint.npz must equal the uninterrupted run's byte for byte.

Prints one JSON line per kill and one summary line (``bit_identical``, times); the exit status
is 0 when the files are identical, 1 when not.

    .venv/bin/python scripts/bench_kill_anywhere.py [--kills 20] [--seed 28] [--workdir DIR] [overrides ...]

Relative paths in the overrides (``population.path=grid.csv``) are taken from ``--workdir``,
where the runs are started.
"""

from __future__ import annotations

import argparse
import bisect
import csv
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

WALL_TIME_KEYS = ("wall_time_s", "search_time_s", "evals_per_s")
COMPARED_FILES = ("convergence.csv", "trajectory.csv", "observers.csv", "config.json")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
POLL_S = 0.01


def command(overrides, run_dir: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "jaxarrival.optimize", *overrides, *extra,
            f"hydra.run.dir={run_dir}"]


def start(cmd, cwd: Path, log: Path) -> subprocess.Popen:
    with open(log, "w") as fh:
        return subprocess.Popen(cmd, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})


SEARCH_END = "search stopped"  # the driver's log line when the search ends (fresh or resumed)


class LogWatch:
    """Whether a process's log (its stdout, PYTHONUNBUFFERED) has shown a line yet."""

    def __init__(self, path: Path, text: str = SEARCH_END):
        self.path, self.text, self.pos, self.seen = path, text, 0, False

    def __call__(self) -> bool:
        if not self.seen:
            try:
                with open(self.path, "rb") as fh:
                    fh.seek(max(0, self.pos - len(self.text)))
                    chunk = fh.read()
                    self.pos = fh.tell()
                self.seen = self.text.encode() in chunk
            except FileNotFoundError:
                pass
        return self.seen


def rows_done(ckpt: Path) -> int:
    """Convergence rows in the checkpoint (grows with every chunk, in any strategy or level);
    -1 while there is none or it cannot be read."""
    try:
        with np.load(ckpt, allow_pickle=False) as d:
            return len(d["convergence"])
    except Exception:  # noqa: BLE001  (not there yet)
        return -1


def newer(path: Path, t0: float) -> bool:
    try:
        return path.stat().st_mtime >= t0
    except FileNotFoundError:
        return False


def timeline(overrides, run_dir: Path, cwd: Path) -> dict:
    """The uninterrupted run, watched: when each checkpoint (by its rows) appeared, when the
    search ended (its log line), when the float64 report's first file (trajectory.csv) appeared,
    when the process ended (s from start)."""
    t0 = time.time()
    log = run_dir.parent / "uninterrupted.log"
    proc = start(command(overrides, run_dir), cwd, log)
    ckpt, seen, last_mtime = run_dir / "checkpoint.npz", [], None
    search_end, ended = None, LogWatch(log)
    while proc.poll() is None:
        if search_end is None and ended():
            search_end = time.time() - t0
        try:
            m = ckpt.stat().st_mtime_ns
        except FileNotFoundError:
            m = None
        if m is not None and m != last_mtime:
            last_mtime = m
            n = rows_done(ckpt)
            if n >= 0 and (not seen or n > seen[-1][1]):
                seen.append((time.time() - t0, n))
        time.sleep(POLL_S)
    end = time.time() - t0
    if proc.returncode != 0:
        raise SystemExit(f"error: the uninterrupted run failed (status {proc.returncode}); see "
                         f"{run_dir.parent / 'uninterrupted.log'}")
    n = rows_done(ckpt)
    if not seen or seen[-1][1] != n:
        seen.append((end, n))
    report_s = (run_dir / "trajectory.csv").stat().st_mtime - t0
    return {"checkpoints": seen, "final_rows": n, "search_end_s": search_end or seen[-1][0],
            "report_s": report_s, "end_s": end}


def check_csv(path: Path) -> None:
    text = path.read_text()
    assert text.endswith("\n"), f"{path.name}: no final line break (truncated)"
    rows = list(csv.reader(text.splitlines()))
    assert rows and all(rows[0]), f"{path.name}: empty header"
    for i, row in enumerate(rows[1:]):
        assert len(row) == len(rows[0]), f"{path.name} row {i + 2}: {len(row)} fields"


def check_run_dir(run_dir: Path, finished: bool = False) -> list[str]:
    """Every file parses completely; hidden temporaries only (none once finished). Returns the
    problems found (empty: all good)."""
    import yaml

    problems = []
    for path in sorted(run_dir.rglob("*")):
        if path.is_dir():
            continue
        rel, name = path.relative_to(run_dir), path.name
        try:
            if name.endswith(".tmp"):
                assert not finished, f"temporary file left after the finished run: {rel}"
                assert name.startswith("."), f"a temporary file a reader could take for a result: {rel}"
            elif path.parent.name == ".hydra" or name.endswith(".yaml"):
                yaml.safe_load(path.read_text())
            elif name.endswith((".json", ".geojson")):
                assert isinstance(json.loads(path.read_text()), dict), f"{rel}: not an object"
            elif name.endswith(".csv"):
                check_csv(path)
            elif name.endswith(".npz"):
                with np.load(path, allow_pickle=False) as d:
                    for key in d.files:
                        np.asarray(d[key])
            elif name.endswith(".png"):
                data = path.read_bytes()
                assert data[:8] == PNG_SIGNATURE and data[-8:-4] == b"IEND", f"{rel}: truncated PNG"
            elif name.endswith((".html", ".kml")):
                text = path.read_text()
                assert text.rstrip().endswith((">",)), f"{rel}: truncated"
            elif name in ("optimize.log", ".lock"):
                pass
            else:
                path.read_bytes()
        except Exception as err:  # noqa: BLE001  (every problem is reported)
            problems.append(f"{rel}: {err}")
    return problems


def comparable(result: dict) -> dict:
    out = {k: v for k, v in result.items() if k not in WALL_TIME_KEYS}
    out["config"] = {k: v for k, v in result["config"].items() if k != "resume"}
    return out


def differences(full: Path, out: Path) -> list[str]:
    """The files that differ between the uninterrupted and the killed-and-resumed run."""
    diff = []
    try:
        a = json.loads((full / "result.json").read_text())
        b = json.loads((out / "result.json").read_text())
        if comparable(a) != comparable(b):
            diff.append("result.json: " + ", ".join(
                k for k in sorted(set(a) | set(b)) if comparable(a).get(k) != comparable(b).get(k)))
    except (OSError, ValueError) as err:
        diff.append(f"result.json: {err}")
    for name in COMPARED_FILES:
        try:
            if (full / name).read_bytes() != (out / name).read_bytes():
                diff.append(name)
        except OSError as err:
            diff.append(f"{name}: {err}")
    with np.load(full / "checkpoint.npz") as x, np.load(out / "checkpoint.npz") as y:
        if x.files != y.files:
            diff.append("checkpoint.npz: other arrays")
        diff.extend(f"checkpoint.npz[{k}]" for k in x.files
                    if k in y.files and x[k].tobytes() != y[k].tobytes())
    return diff


def kill_targets(rng: random.Random, n: int, tl: dict) -> list[float]:
    """``n`` sorted moments of the uninterrupted run's timeline (s): uniform over all of it,
    but (from three kills on) one of them in the float64 re-evaluation and one in the final
    writing, which together are a few per cent of a long run and a uniform draw would miss."""
    end, search_end, report = tl["end_s"], tl["search_end_s"], tl["report_s"]
    if n < 3:
        return sorted(rng.uniform(0.0, end) for _ in range(n))
    return sorted([*(rng.uniform(0.0, end) for _ in range(n - 2)),
                   rng.uniform(search_end, report), rng.uniform(report, report + 0.9 * (end - report))])


def wait_and_kill(proc, log: Path, target_s: float, tl: dict, ckpt: Path, rows_at_start: int,
                  t_start: float) -> dict:
    """Kill ``proc`` at the point of the uninterrupted timeline ``target_s`` stands for.

    A moment of the search is a checkpoint (by its rows) plus a random part of the next chunk; a
    moment before the first checkpoint is that long after the start; a moment after the search
    is that long after this process's own end of the search (its log line).
    """
    cps = tl["checkpoints"]
    times = [t for t, _ in cps]
    i = bisect.bisect_right(times, target_s) - 1
    if target_s >= tl["search_end_s"]:  # the float64 re-evaluation or the writing
        ended = LogWatch(log)
        while proc.poll() is None and not ended():
            time.sleep(POLL_S)
        deadline = time.time() + (target_s - tl["search_end_s"])
    elif i >= 0 and cps[i][1] > rows_at_start:  # in the search, past this process's checkpoint
        while proc.poll() is None and rows_done(ckpt) < cps[i][1]:
            time.sleep(POLL_S)
        deadline = time.time() + (target_s - times[i])
    elif i < 0:  # the start-up, before the first checkpoint
        deadline = t_start + target_s
    else:  # at or before the checkpoint resumed from: its start-up, then as far past it
        deadline = t_start + times[0] + (target_s - times[i])
    while time.time() < deadline and proc.poll() is None:
        time.sleep(POLL_S)
    alive = proc.poll() is None
    if alive:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    return {"alive": alive, "at_s": round(time.time() - t_start, 3)}


def phase(run_dir: Path, t_start: float, final_rows: int) -> str:
    if rows_done(run_dir / "checkpoint.npz") < final_rows:
        return "start-up or search"
    if not newer(run_dir / "trajectory.csv", t_start):
        return "float64 re-evaluation (or start-up of a finished search)"
    return "writing"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--seed", type=int, default=28)
    ap.add_argument("--workdir", type=Path, default=None,
                    help="where the runs start and their directories go (default: a new temporary one)")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    work = (args.workdir or Path(tempfile.mkdtemp(prefix="kill-anywhere-"))).resolve()
    work.mkdir(parents=True, exist_ok=True)
    full, out = work / "uninterrupted", work / "killed"
    rng = random.Random(args.seed)
    t_all = time.time()

    tl = timeline(args.overrides, full, work)
    print(json.dumps({"uninterrupted_s": round(tl["end_s"], 2), "checkpoints": len(tl["checkpoints"]),
                      "report_s": round(tl["report_s"], 2), "workdir": str(work)}), flush=True)
    targets = kill_targets(rng, args.kills, tl)
    ckpt, ok, killed = out / "checkpoint.npz", True, 0
    finished_early = False
    for k, target in enumerate(targets):
        fresh = rows_done(ckpt) < 0  # killed before its first checkpoint: run it again
        extra = () if fresh else (f"resume={out}",)
        run_dir = out if fresh else work / f"resumer-{k}"
        rows_before = rows_done(ckpt)
        t_start = time.time()
        log = work / f"kill-{k}.log"
        proc = start(command(args.overrides, run_dir, *extra), work, log)
        res = wait_and_kill(proc, log, target, tl, ckpt, rows_before, t_start)
        problems = check_run_dir(out)
        ok &= not problems
        line = {"kill": k + 1, "target_s": round(target, 3), **res,
                "phase": phase(out, t_start, tl["final_rows"]) if res["alive"] else "ended",
                "rows": rows_done(ckpt), "exit": proc.returncode, "files_ok": not problems}
        if problems:
            line["problems"] = problems[:5]
        print(json.dumps(line), flush=True)
        if res["alive"]:
            killed += 1
        elif proc.returncode != 0:
            # an exit before the kill that is not a finished run: a real failure
            print(json.dumps({"error": f"run exited with status {proc.returncode} before its kill",
                              "log": str(work / f"kill-{k}.log")}), flush=True)
            ok = False
        if (out / "result.json").exists() and not res["alive"]:
            finished_early = True
            break

    t_resume = time.time()
    res = subprocess.run(command(args.overrides, work / "resumer-last", f"resume={out}"), cwd=work,
                         capture_output=True, text=True)
    if res.returncode != 0:
        print(json.dumps({"error": "the last resume failed", "stderr": res.stderr[-2000:]}), flush=True)
        return 1
    problems = check_run_dir(out, finished=True)
    diff = differences(full, out)
    identical = not diff and not problems and ok
    print(json.dumps({
        "kills": args.kills, "killed": killed, "seed": args.seed, "finished_before_a_kill": finished_early,
        "bit_identical": not diff, "files_ok_after_every_kill": ok and not problems,
        "differences": diff, "uninterrupted_s": round(tl["end_s"], 2),
        "last_resume_s": round(time.time() - t_resume, 2), "total_s": round(time.time() - t_all, 2),
        "overrides": args.overrides}), flush=True)
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
