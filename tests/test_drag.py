"""Drag curves, BC bands and the G1 -> G7 form-factor conversion, held against the raw BRL tables."""

import itertools
import csv
from pathlib import Path

import numpy as np
import pytest

import reconstruct.data
from reconstruct.physics import drag
from reconstruct.units import FT, GRAIN, INCH

DATA = Path(reconstruct.data.__file__).parent


def raw_table(name):
    with open(DATA / f"drag_{name}.csv") as fh:
        rows = [r for r in csv.reader(l for l in fh if not l.startswith("#"))][1:]
    return {float(m): float(c) for m, c in rows}


G1, G7 = raw_table("G1"), raw_table("G7")
COMMON = sorted(set(G1) & set(G7))


def test_tables_full_resolution():
    assert len(G1) == 79 and len(G7) == 84


@pytest.mark.parametrize("name,table", [("G1", G1), ("G7", G7)])
def test_standard_curve_passes_through_nodes(name, table):
    curve = drag.standard(name)
    m = np.array(sorted(table))
    np.testing.assert_allclose(curve.cd(m), [table[x] for x in m], rtol=2e-6)


def test_pchip_does_not_overshoot_between_nodes():
    curve = drag.standard("G7")
    m = np.array(sorted(G7))
    for a, b in itertools.pairwise(m):
        mid = curve.cd(np.linspace(a, b, 11))
        lo, hi = min(G7[a], G7[b]), max(G7[a], G7[b])
        assert mid.min() >= lo - 1e-12 and mid.max() <= hi + 1e-12


def test_sectional_density_matches_seed002_table3():
    # Seed 002 Table 3: 168 gr -> 0.253, 175 gr -> 0.264, 147 gr -> 0.221 lb/in^2 (d = 0.308 in)
    for gr, sd in [(168, 0.253), (175, 0.264), (147, 0.221), (150, 0.226)]:
        assert drag.sectional_density(gr * GRAIN, 0.308 * INCH) == pytest.approx(sd, abs=6e-4)


@pytest.mark.parametrize("mach", [0.5, 0.8, 0.9, 1.0, 1.2, 1.5, 2.0, 3.0])
def test_g1_bc_to_g7_form_factor(mach):
    """i7(M) = i1 * Cd_G1(M) / Cd_G7(M), checked at Mach numbers where both raw tables have nodes."""
    assert mach in COMMON
    m, d, bc = 150 * GRAIN, 0.308 * INCH, 0.417
    curve = drag.from_bc(bc, "G1", m, d)
    i1 = drag.sectional_density(m, d) / bc
    expected = i1 * G1[mach] / G7[mach]
    assert drag.g7_form_factor(curve, mach) == pytest.approx(expected, rel=5e-6)


def test_bc_bands_pick_the_band_of_the_velocity():
    m, d = 150 * GRAIN, 0.308 * INCH
    bands = [drag.BCBand(0.417, 2800 * FT), drag.BCBand(0.397, 1800 * FT), drag.BCBand(0.355, 0.0)]
    curve = drag.from_bc_bands(bands, "G1", m, d)
    sd = drag.sectional_density(m, d)
    a = drag.METRO_SOUND_SPEED
    for v_fps, bc in [(3000, 0.417), (2500, 0.397), (1200, 0.355)]:
        mach = v_fps * FT / a
        assert curve.cd(mach) == pytest.approx(sd / bc * drag.standard("G1").cd(mach), rel=1e-9)


def test_seed002_paper_mode_applies_g1_bands_to_g7():
    m, d = 150 * GRAIN, 0.308 * INCH
    bands = [drag.BCBand(0.417, 2800 * FT), drag.BCBand(0.397, 1800 * FT), drag.BCBand(0.355, 0.0)]
    paper = drag.from_bc_bands(bands, "G1", m, d, paper_mode=True)
    right = drag.from_bc_bands(bands, "G1", m, d)
    mach = 2500 * FT / drag.METRO_SOUND_SPEED
    sd = drag.sectional_density(m, d)
    assert paper.cd(mach) == pytest.approx(sd / 0.397 * drag.standard("G7").cd(mach), rel=1e-9)
    # The paper's reading halves the drag of a G1-referenced bullet at supersonic speed.
    assert paper.cd(mach) / right.cd(mach) == pytest.approx(drag.standard("G7").cd(mach) / drag.standard("G1").cd(mach), rel=1e-9)
    assert paper.cd(mach) < 0.6 * right.cd(mach)


def test_constant_and_yaw_drag():
    c = drag.constant(0.3, cd_alpha2=2.5)
    assert c.cd(np.array([0.5, 2.0])) == pytest.approx([0.3, 0.3])
    assert c.cd(1.0, alpha2=0.01) == pytest.approx(0.3 + 2.5 * 0.01)


def test_table_errors():
    with pytest.raises(ValueError):
        drag.from_table([1.0, 0.5], [0.3, 0.2])
    with pytest.raises(ValueError):
        drag.from_table([0.5, 1.0], [0.3, -0.2])


@pytest.mark.parametrize("name", ["G2", "G5", "G6", "G8", "GS", "RA4"])
def test_other_standard_functions_load_with_source(name):
    text = (DATA / f"drag_{name}.csv").read_text()
    assert "Source:" in text
    t = raw_table(name)
    curve = drag.standard(name)
    m = np.array(sorted(t))
    np.testing.assert_allclose(curve.cd(m), [t[x] for x in m], rtol=2e-6)


def test_pchip_is_scipys_bit_for_bit():
    """drag.pchip (written out: scipy.interpolate's import costs 0.36 s of a command) against
    scipy.interpolate.PchipInterpolator, every standard table on the fine grid and random tables with flat runs,
    sign changes and two points: identical to the last bit."""
    from scipy.interpolate import PchipInterpolator
    for name in drag.STANDARD_FUNCTIONS:
        m, cd, _ = drag._read_table(name)
        q = np.clip(drag._GRID, m[0], m[-1])
        np.testing.assert_array_equal(drag.pchip(m, cd, q), PchipInterpolator(m, cd)(q))
    rng = np.random.default_rng(0)
    for _ in range(200):
        n = int(rng.integers(2, 30))
        x = np.cumsum(rng.uniform(0.01, 1.0, n))
        y = [rng.uniform(0.1, 1.0, n), np.round(rng.uniform(0, 3, n)), np.sort(rng.uniform(0, 1, n))][_ % 3]
        q = np.concatenate([np.linspace(x[0], x[-1], 500), x])
        np.testing.assert_array_equal(drag.pchip(x, y, q), PchipInterpolator(x, y)(q))
