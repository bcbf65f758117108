"""bench/eevee.py's mosaics each in a child process under a time limit.

Mesa's software GLSL compiler can take far longer than the shader's size suggests (one mosaic of 22 fractal
nodedefs never finished in 105 minutes, while four of them compiled in 8 s), and a stalled compile holds Blender's
main thread, so nothing inside the process can stop it. Here every mosaic renders in its own process
(``bench/eevee.py --worker SPEC``); a mosaic that overruns the limit is killed and split in four, down to single
graphs, and a graph that overruns alone is reported as not rendered with the limit it overran. The parent keeps
the results and writes the report after every mosaic, so a long run can be read while it goes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np

SPLIT = 4


def not_rendered(case, note: str) -> dict:
    return {"type": case.type, "eevee_vs_cycles": None, "eevee_vs_eval": None, "cycles_vs_eval": None,
            "agrees": False, "note": note}


def measure_isolated(cases: list, chunks: list[tuple[int, list]], tiles: int, tile_px: int, work: Path,
                     timing: dict, limit: float, progress: Callable[[], None]) -> list[np.ndarray]:
    """Render each chunk in a worker process within ``limit`` seconds; fills each case's result and returns the
    sheet rows of the mosaics that rendered."""
    rows: list[np.ndarray] = []
    queue = deque(chunks)
    timing.setdefault("timed_out_seconds", 0.0)
    timing.setdefault("timeouts", 0)
    while queue:
        start, chunk = queue.popleft()
        t0 = time.perf_counter()
        outcome, payload = run_worker(chunk, start, tiles, tile_px, work, limit)
        if outcome == "timeout":
            timing["timed_out_seconds"] += time.perf_counter() - t0
            timing["timeouts"] += 1
            if len(chunk) == 1:
                chunk[0].result = not_rendered(chunk[0], f"Eevee's shader compile didn't finish in {limit:g} s")
            else:
                size = -(-len(chunk) // SPLIT)
                parts = [(start + i, chunk[i:i + size]) for i in range(0, len(chunk), size)]
                queue.extendleft(reversed(parts))
            print(f"eevee: mosaic of {len(chunk)} from #{start} overran {limit:g} s"
                  + (", split" if len(chunk) > 1 else ""), file=sys.stderr, flush=True)
        elif outcome == "failed":
            for case in chunk:
                case.result = not_rendered(case, "the worker failed: " + payload[-300:])
        else:
            results, row, child = payload
            for case, result in zip(chunk, results, strict=True):
                case.result = result
            rows.append(row)
            for key in ("cycles_seconds", "eevee_seconds", "materials"):
                timing[key] += child[key]
        progress()
    return rows


def run_worker(chunk: list, start: int, tiles: int, tile_px: int, work: Path, limit: float):
    """("done", (results, sheet row, timing)) or ("timeout", None) or ("failed", the worker's stderr)."""
    result = work / f"worker_{start}_{len(chunk)}.json"
    spec = work / f"spec_{start}_{len(chunk)}.json"
    spec.write_text(json.dumps({"cases": [[c.kind, c.key] for c in chunk], "tiles": tiles, "tile_px": tile_px,
                                "start": start, "work": str(work), "result": str(result)}))
    # its own session, so the kill reaches Mesa's compiler threads and anything Blender started
    proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("eevee.py")), "--worker", str(spec)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=limit)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return "timeout", None
    if proc.returncode != 0 or not result.exists():
        return "failed", f"exit {proc.returncode}: {err}"
    done = json.loads(result.read_text())
    return "done", (done["results"], np.load(result.with_suffix(".npy")), done["timing"])


def worker(spec_path: Path, collect: Callable, measure_mosaic: Callable, instrument: Callable) -> int:
    """The child's side: import the spec's cases (in its order), render them as one mosaic, write the results."""
    spec = json.loads(spec_path.read_text())
    work = Path(spec["work"])
    wanted = [tuple(pair) for pair in spec["cases"]]
    pool = {(c.kind, c.key): c for c in collect(wanted, work)}
    chunk = [pool[pair] for pair in wanted]
    timing = {"cycles_seconds": 0.0, "eevee_seconds": 0.0, "materials": 0}
    inst = instrument(spec["tiles"] * spec["tile_px"], work / f"exr_{spec['start']}_{len(chunk)}")
    row = measure_mosaic(chunk, spec["start"], inst, spec["tiles"], work, timing)
    result = Path(spec["result"])
    np.save(result.with_suffix(".npy"), row)
    result.write_text(json.dumps({"results": [c.result for c in chunk], "timing": timing}))
    return 0
