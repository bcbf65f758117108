"""Eevee renders what Cycles renders: the nested samples and a dozen mapped families, through bench/eevee.py.

One mosaic material (one Eevee shader compile, about a minute on software OpenGL) holds every case; the bench
runs as a subprocess, as a user runs it, and its report is checked.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from .harness import ROOT

pytestmark = pytest.mark.slow

# Measured differences, recorded in fidelity/known_differences.md §5: with the default image filtering, Eevee's
# Linear image lookups here go through the software OpenGL's anisotropic filter (an elliptical weighted average,
# about a texel of Gaussian blur even when magnified) and decode sRGB texels before filtering; Cycles and the core
# filter bilinearly and convert after (0.115 on the image sample). Only Eevee's comparisons of the default import
# are waived for these: the core's evaluation and Cycles' render of them are still checked, and the samples
# imported with image_filtering="exact" are all checked in Eevee too.
KNOWN = {"nested_inherited_image.mtlx:textureNG/out"}
TOLERANCE = 1e-3  # Eevee's film holds half floats (relative above 1)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("eevee")
    done = subprocess.run([sys.executable, str(ROOT / "bench" / "eevee.py"), "--out", str(out), "--subset"],
                          capture_output=True, text=True, timeout=1500)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]
    assert (out / "contact_sheet.png").stat().st_size > 0
    return json.loads((out / "report.json").read_text())


def test_samples_render_in_eevee_as_the_core_evaluates(report):
    samples = report["samples"]
    assert len(samples) >= 6 and "nested_inherited_image.mtlx:textureNG/out" in samples
    for key, entry in samples.items():
        # every sample, the image one included, is evaluated by the core and rendered by Cycles as evaluated
        assert entry["eevee_vs_eval"] is not None and entry["cycles_vs_eval"] is not None, (key, entry)
        assert entry["cycles_vs_eval"] <= TOLERANCE, (key, entry)
        if key in KNOWN:
            continue
        assert entry["eevee_vs_eval"] <= TOLERANCE, (key, entry)
        assert entry["eevee_vs_cycles"] <= TOLERANCE, (key, entry)


def test_exact_image_filtering_renders_every_sample_in_eevee_as_the_core_evaluates(report):
    exact = report["samples_exact"]
    assert set(exact) == set(report["samples"])
    for key, entry in exact.items():  # the image sample included: no waiver with the exact recipe
        assert entry["eevee_vs_eval"] is not None and entry["eevee_vs_eval"] <= TOLERANCE, (key, entry)
        assert entry["cycles_vs_eval"] <= TOLERANCE, (key, entry)
        assert entry["eevee_vs_cycles"] <= TOLERANCE, (key, entry)
    for key in KNOWN:  # the default import's difference stays measured and reported
        assert report["samples"][key]["eevee_vs_eval"] is not None, report["samples"][key]


def test_mapped_families_agree_with_cycles(report):
    nodedefs = report["nodedefs"]
    assert len(nodedefs) >= 12, report["not_compared"]
    disagree = {k: v for k, v in nodedefs.items() if not v["agrees"] and k not in KNOWN}
    assert not disagree
    for key, entry in nodedefs.items():
        if entry["eevee_vs_eval"] is not None and entry["cycles_vs_eval"] is not None \
                and entry["cycles_vs_eval"] <= 1e-4:
            assert entry["eevee_vs_eval"] <= TOLERANCE, (key, entry)
