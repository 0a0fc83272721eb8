"""Spin, gyroscopic and dynamic stability (McCoy MEB ch. 10) against McCoy's published Example 9.1."""

import math
from pathlib import Path

import numpy as np
import pytest

import reconstruct.data
from reconstruct.physics import aero as aeromod
from reconstruct.physics import stability as st
from reconstruct.physics.atmosphere import StandardAtmosphere

REF = Path(reconstruct.data.__file__).resolve().parent / "reference"  # packaged copy of ../shared/reference
FT = 0.3048


@pytest.fixture(scope="module")
def mccoy_csv():
    return aeromod.from_reference_csv(REF / "mccoy_308_168gr_sierra_M852_aero.csv",
                                      REF / "mccoy_308_168gr_physical.csv",
                                      REF / "mccoy_308_168gr_cmpa_yaw_table.csv")


def _published(quantity):
    import csv
    with open(REF / "reference_outputs" / "mccoy_published_checks.csv") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    return float(next(r for r in rows if r["case"].startswith("McCoy Ex9.1") and r["quantity"] == quantity)["published_value"])


def test_spin_rate_both_conventions():
    # 2600 ft/s through a 1-ft twist: exactly 2600 turns per second
    p = st.spin_rate(2600 * FT, 12 * 0.0254)
    assert p / (2 * math.pi) == pytest.approx(2600.0, rel=1e-12)
    d = 0.00782
    assert st.spin_rate(2600 * FT, twist_calibres=12 * 0.0254 / d, diameter=d) == pytest.approx(p, rel=1e-12)
    assert st.spin_rate(2600 * FT, -12 * 0.0254) == pytest.approx(-p)   # left-hand twist
    with pytest.raises(ValueError):
        st.spin_rate(800.0, twist_calibres=18)                            # calibres need the diameter


def test_mccoy_example_9_1_muzzle_sg(mccoy_csv):
    atm = StandardAtmosphere()
    rho, a = atm.density_and_sound_speed(np.array([0.0]))
    v = 2600 * FT
    p = st.spin_rate(v, 12 * 0.0254)
    cma = float(mccoy_csv.coeff("CM_alpha0", v / a[0]))
    sg = st.gyroscopic_sg(mccoy_csv.ix, mccoy_csv.iy, p, float(rho[0]), mccoy_csv.diameter, v, cma)
    assert sg == pytest.approx(_published("muzzle Sg"), abs=0.01)
    # the linear theory's P^2/4M is the same number
    lt = st.linear_theory(mccoy_csv, v / a[0], float(rho[0]), v, p, 0.010886)
    assert lt.sg == pytest.approx(sg, rel=1e-9)


def test_first_maximum_yaw_linear_theory(mccoy_csv):
    v = 2600 * FT
    lt = st.linear_theory(mccoy_csv, v / 340.294, 1.225, v, st.spin_rate(v, 0.3048), 0.010886)
    assert math.degrees(lt.first_max_yaw(25.0)) == pytest.approx(2.0, abs=0.1)
    # McCoy's set: fast mode damped, slow mode undamped at the muzzle (the Fig. 9.4 limit cycle)
    assert lt.damp_f < 0 < lt.damp_s
    assert not lt.dynamically_stable


def test_packaged_set_equals_reference_csv(mccoy_csv):
    pkg = aeromod.mccoy_308_168()
    m = np.linspace(0, 3, 61)
    for c in ("CD0", "CD_delta2", "CL_alpha", "CM_alpha0", "CM_alpha2", "CMq_plus_CMalphadot", "Clp"):
        np.testing.assert_allclose(pkg.coeff(c, m), mccoy_csv.coeff(c, m), err_msg=c)
    np.testing.assert_allclose(pkg.cmpa(m, 4.0), mccoy_csv.cmpa(m, 4.0))
    assert (pkg.ix, pkg.iy, pkg.diameter) == (mccoy_csv.ix, mccoy_csv.iy, mccoy_csv.diameter)


def test_convention_conversions():
    m = np.array([0.5, 2.0])
    base = dict(CD0=(m, np.array([0.2, 0.3])), CN_alpha=(m, np.array([2.2, 3.3])), Clp=(m, np.array([-0.02, -0.02])),
                CMq=(m, np.array([-10.0, -10.0])), CP=(m, np.array([1.5, 1.5])))
    a = aeromod.build("t", 0.01, 1e-8, 1e-7, base, conventions={"spin": "pd/2V", "damping": "qd/2V",
                      "normal_force": "CN_alpha", "moment_reference": "cp_from_nose"}, length=0.04, cg_from_base=0.015)
    np.testing.assert_allclose(a.coeff("CL_alpha", m), [2.0, 3.0])        # CL = CN - CD0
    np.testing.assert_allclose(a.coeff("Clp", m), [-0.01, -0.01])         # pd/2V -> pd/V halves
    np.testing.assert_allclose(a.coeff("CMq_plus_CMalphadot", m), [-5.0, -5.0])
    # CP 1.5 cal from the nose, CG 2.5 cal from the nose: CP ahead of CG -> overturning, CMa = CNa * 1.0
    np.testing.assert_allclose(a.coeff("CM_alpha0", m), [2.2, 3.3])
    with pytest.raises(ValueError):
        aeromod.build("t", 0.01, 1e-8, 1e-7, {"CN_alpha": base["CN_alpha"]})


def test_stability_report_warns():
    from reconstruct.projectiles import bullets
    proj = bullets.load("mccoy-308-168-sierra-m852")
    atm = StandardAtmosphere()
    a = aeromod.mccoy_308_168()
    ok = st.stability_report(proj, 2600 * FT, atm, a)
    assert ok["sg_muzzle"] == pytest.approx(1.70, abs=0.01) and ok["verdict"] == "stable"
    from dataclasses import replace
    slow = st.stability_report(replace(proj, twist=16 * 0.0254), 2600 * FT, atm, a)   # Sg ~ 0.96
    assert slow["sg_muzzle"] < 1.0 and any("unstable" in w for w in slow["warnings"])
    marginal = st.stability_report(replace(proj, twist=14.5 * 0.0254), 2600 * FT, atm, a)
    assert 1.0 < marginal["sg_muzzle"] < st.SG_MARGINAL and any("marginal" in w for w in marginal["warnings"])
