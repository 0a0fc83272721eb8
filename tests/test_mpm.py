"""Modified point-mass: reduces to point-mass without spin; yaw of repose; spin drift sign and size."""

import math
from dataclasses import replace

import numpy as np
import pytest

from reconstruct.physics import aero as aeromod
from reconstruct.projectiles import bullets
from reconstruct.physics import drag
from reconstruct.physics.atmosphere import StandardAtmosphere
from reconstruct.inputs.shot import Launch, ModelSettings, Shot
from reconstruct.flight.simulate import simulate
from reconstruct.flight.solvers.mpm import litz_spin_drift, simulate_mpm
from reconstruct.physics.stability import miller_sg_for

AERO = aeromod.mccoy_308_168()
RANGES = (300.0, 600.0, 900.0)


def _shot(twist=0.3048, qe=0.6, ranges=RANGES, **model):
    proj = bullets.load("mccoy-308-168-sierra-m852")
    proj = replace(proj.with_drag(drag.from_table(*AERO.tables["CD0"], interpolation="linear")), twist=twist,
                   diameter=AERO.diameter)  # the coefficients refer to d = 7.82 mm (db: 0.308 in = 7.8232 mm)
    return Shot(proj, StandardAtmosphere(), Launch(792.48, math.radians(qe), muzzle_height=50.0),
                model=ModelSettings(ranges=ranges, **model))


def test_no_spin_is_point_mass():
    shot = _shot(method="dopri5")  # the same integrator for both, so the comparison is an identity
    pm = simulate(shot)
    mp = simulate_mpm(shot, AERO, spin=0.0)
    np.testing.assert_allclose(mp.pos, pm.pos, atol=1e-6)
    assert np.all(mp.extra["yaw_of_repose_deg"] == 0)


def test_yaw_of_repose_at_muzzle():
    """alpha_R = 2 Ix p g cos(theta) / (rho S d V^3 CM_alpha) for a path bending under gravity alone."""
    shot = _shot(ranges=(0.0, 1.0))
    tr = simulate_mpm(shot, AERO)
    v, qe = 792.48, math.radians(0.6)
    d = AERO.diameter
    S = math.pi * d * d / 4
    p = 2 * math.pi * v / 0.3048
    cma = float(AERO.coeff("CM_alpha0", v / 340.294))
    expect = 2 * AERO.ix * p * 9.80665 * math.cos(qe) / (1.225 * S * d * v**3 * cma)
    assert math.radians(tr.extra["yaw_of_repose_deg"][0]) == pytest.approx(expect, rel=2e-3)
    assert tr.extra["yaw_of_repose_right_deg"][0] > 0          # nose right for a right-hand twist


def test_spin_drift_right_hand_right_left_hand_left_and_litz():
    rh = simulate_mpm(_shot(), AERO)
    lh = simulate_mpm(_shot(twist=-0.3048), AERO)
    assert np.all(rh.pos[:, 2] > 0) and np.all(lh.pos[:, 2] < 0)
    np.testing.assert_allclose(lh.pos[:, 2], -rh.pos[:, 2], rtol=1e-6)
    # Litz: 1.25 (Sg + 1.2) t^1.83 in, with Miller's Sg as Litz uses it. Stated tolerance: 35 %
    # (Litz's fit runs ~25 % above McCoy's coefficients for this bullet).
    sg = miller_sg_for(rh_proj := _shot().projectile, 792.48, StandardAtmosphere())
    assert rh_proj.twist > 0
    litz = litz_spin_drift(sg, rh.t)
    np.testing.assert_allclose(rh.pos[:, 2], litz, rtol=0.35)
    # no lift -> no spin drift (lift on the yaw of repose is the mechanism)
    nolift = simulate_mpm(_shot(), AERO, lift_factor=0.0)
    assert np.all(np.abs(nolift.pos[:, 2]) < 0.02 * rh.pos[:, 2])


def test_form_factor_is_drag_scale():
    shot = _shot(ranges=(600.0,), method="dopri5")  # same integrator: an identity
    a = simulate_mpm(shot, AERO, form_factor=1.1, spin=0.0)
    pm = simulate(replace(shot, projectile=shot.projectile.with_drag(shot.projectile.drag.scaled(1.1))))
    np.testing.assert_allclose(a.pos, pm.pos, atol=1e-6)
    assert a.t[0] > simulate_mpm(shot, AERO, spin=0.0).t[0]
