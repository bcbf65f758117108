"""bench/eevee.py's outputs: DIR/report.json and DIR/contact_sheet.png."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from fidelity_lib import draw_text, write_png

TOLERANCE = 1e-3  # Eevee's film holds half floats (relative above 1)


def contact_sheet(rows: list[np.ndarray], path: Path) -> None:
    if not rows:
        return
    scale = max(1, 96 // rows[0].shape[0])
    big = [np.repeat(np.repeat(r, scale, axis=0), scale, axis=1) for r in rows]
    canvas = np.concatenate([np.pad(b, ((0, 4), (0, 0), (0, 0))) for b in big], axis=0)
    labels = np.zeros((9, canvas.shape[1], 3))
    width = big[0].shape[1] // 3
    for i, text in enumerate(("EEVEE", "CYCLES", "DIFF X100")):
        draw_text(labels, text, 2 + i * width, 2)
    write_png(path, np.concatenate([labels, canvas], axis=0))


def write_report(out: Path, found: dict[str, list], skipped: dict, timing: dict, seconds: float,
                 tiles: int, tile_px: int, partial: bool) -> dict:
    samples, exact = found["samples"], found["samples_exact"]
    measured = [c for c in found["nodedefs"] if c.result]
    compared = [c for c in measured if c.result["eevee_vs_cycles"] is not None]
    report = {
        "nodedefs": {c.key: c.result for c in measured},
        "samples": {c.key: c.result for c in samples if c.result},
        "samples_exact": {c.key: c.result for c in exact if c.result},
        "nodedefs_exact": {c.key: c.result for c in found["nodedefs_exact"] if c.result},
        "not_compared": skipped,
        "summary": {
            "partial": partial,
            "compared": len(compared),
            "agree": sum(1 for c in compared if c.result["agrees"]),
            "not_rendered": len(measured) - len(compared),
            "nodedefs_exact": len(found["nodedefs_exact"]),
            "nodedefs_exact_agree": sum(1 for c in found["nodedefs_exact"] if c.result and c.result["agrees"]),
            "samples": len(samples),
            "samples_within_eval": _within(samples, "eevee_vs_eval"),
            "samples_cycles_within_eval": _within(samples, "cycles_vs_eval"),
            "samples_exact_within_eval": _within(exact, "eevee_vs_eval"),
            "samples_exact_cycles_within_eval": _within(exact, "cycles_vs_eval"),
            "tolerance": TOLERANCE,
            "tiles": tiles, "tile_px": tile_px,
            "materials": timing["materials"],
            "eevee_seconds": round(timing["eevee_seconds"], 1),
            "cycles_seconds": round(timing["cycles_seconds"], 1),
            "timeouts": timing.get("timeouts", 0),
            "timed_out_seconds": round(timing.get("timed_out_seconds", 0.0), 1),
            "seconds": round(seconds, 1),
        },
    }
    (out / "report.json").write_text(json.dumps(report, indent=1, sort_keys=True))
    return report


def _within(cases: list, key: str) -> int:
    """How many cases have ``key`` measured and within the tolerance (0 counts: `or` would drop it)."""
    return sum(1 for c in cases if c.result.get(key) is not None and c.result[key] <= TOLERANCE)
