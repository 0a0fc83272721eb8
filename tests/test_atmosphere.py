"""Tests of reconstruct.physics.atmosphere against values that do not come from the code itself.

Reference values and their sources (each test repeats the one it uses):
* MathWorks Aerospace Toolbox ``atmosisa`` documentation example (input = *geopotential* height):
  https://mathworks.com/help/releases/R2021a/aerotbx/ug/atmosisa.html
* U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562), Table I, geometric altitude, metric units, pp. 53-65, as
  printed (T to 3 decimals, p and rho to 5 significant figures). Read from a page-referenced transcription of
  Table I in a public test-vector generator (GitHub code corpus); every value agrees with the PDAS atmos76 tables.
* Cramer, J. Acoust. Soc. Am. 93(5) 2510 (1993): dry air at 101.325 kPa, 400 ppm CO2: 331.45 m/s at 0 degC and
  343.36 m/s at 20 degC (as pinned from the paper in the CRAN package 'sonar', tests/testthat/test-soundSpeed.R).
* NPL speed-of-sound calculator (R. Lord, after Cramer 1993 + Davis 1992 p_sv, x_CO2 = 0.0004): 343.99 m/s at
  20 degC, 101.325 kPa, 50 % RH (the value quoted in the brief; not found in the stored corpora, so it is held to
  its printed precision only, +-0.005 m/s).
* Army Standard Metro: 59 degF, 750 mmHg, 78 % RH, rho = 0.0751 lb/ft^3 = 1.2034 kg/m^3, Sierra Bullets,
  sierrabullets.com/exterior-ballistics/5-1-effects-of-altitude-and-atmospheric-conditions/.
* Saturation vapour pressure of water, IAPWS-95 (Wagner & Pruss 2002): 611.657 Pa at 273.16 K, 2339.3 Pa at
  293.15 K, 4246.9 Pa at 303.15 K.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from reconstruct.physics import atmosphere as atm
from reconstruct.physics.atmosphere import (
    ARMY_STANDARD_METRO, ConstantAtmosphere, ProfileAtmosphere, StandardAtmosphere, StationAtmosphere,
    army_standard_metro, atmosphere_from_table, cipm2007_density, dalton_density, read_profile_csv,
    saturation_vapour_pressure, speed_of_sound_humid, us1976,
)
from reconstruct.errors import InputError

REPO = Path(__file__).resolve().parents[1]
EXAMPLE_CSV = REPO / "cases" / "data" / "radiosonde_example.csv"

G0, R_STAR, M0 = 9.80665, 8.31432, 0.0289644  # US1976 defining constants (Table 2), for independent checks


def half_ulp(printed: float, sig: int = 5) -> float:
    """Half a unit in the last place of a value printed to ``sig`` significant figures."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(printed))) - (sig - 1))


# ---------------------------------------------------------------------------------------------------------------
# US Standard Atmosphere 1976
# ---------------------------------------------------------------------------------------------------------------
def test_sea_level_is_icao():
    st = us1976(0.0)
    assert float(st.temperature_K) == pytest.approx(288.15, abs=1e-12)
    assert float(st.pressure_Pa) == pytest.approx(101325.0, abs=1e-9)
    # ICAO/US1976 sea-level density 1.2250 kg/m^3 and speed of sound 340.294 m/s (printed values).
    assert float(st.density_kgm3) == pytest.approx(1.2250, abs=half_ulp(1.2250))
    assert float(st.sound_speed_mps) == pytest.approx(340.294, abs=0.0005)
    assert atm.ICAO_SEA_LEVEL_DENSITY_KGM3 == pytest.approx(1.2250, abs=half_ulp(1.2250))
    assert atm.ICAO_SEA_LEVEL_SOUND_SPEED_MPS == pytest.approx(340.294, abs=0.0005)


@pytest.mark.parametrize("h, T, a, p, rho", [
    # MathWorks atmosisa example: [T, a, P, rho] = atmosisa([1000 11000 20000]); atmosisa takes GEOPOTENTIAL height.
    (1000.0, 281.6500, 336.4341, 8.9875e4, 1.1116),
    (11000.0, 216.6500, 295.0696, 2.2632e4, 0.3639),
    (20000.0, 216.6500, 295.0696, 0.5475e4, 0.0880),
])
def test_atmosisa_geopotential(h, T, a, p, rho):
    st = us1976(h, geopotential=True)
    # Tolerances: half a unit in the last printed digit of each MathWorks value.
    assert float(st.temperature_K) == pytest.approx(T, abs=0.00005)
    assert float(st.sound_speed_mps) == pytest.approx(a, abs=0.00005)
    assert float(st.pressure_Pa) == pytest.approx(p, abs=half_ulp(p, 5 if p > 1e4 else 4))
    assert float(st.density_kgm3) == pytest.approx(rho, abs=0.00005)


# U.S. Standard Atmosphere 1976, Table I (geometric altitude), values as printed:
# (Z [m], T [K], p [mb], rho [kg/m^3], page, tolerance on p in units of the last printed digit).
US1976_TABLE_I = [
    (1000, 281.651, 8.9876e2, 1.1117e0, 53, 0.5),
    (5000, 255.676, 5.4048e2, 7.3643e-1, 55, 0.5),
    # Geometric 11 km is 10 981 m' geopotential, still in the troposphere: 216.774 K, NOT 216.65 K.
    # Its printed pressure 2.2699e2 mb is the one value here the closed form (22699.96 Pa, i.e. 227.00 mb) does not
    # reproduce to half a unit: a second transcription of the same table gives 22699.9 Pa, so the document's own
    # value lies 0.06-0.96 Pa (< 4.3e-5) below the closed form of its defining constants, presumably its 1976
    # arithmetic. Held to one unit in the last printed place; reported as a doubt, not absorbed into the model.
    (11000, 216.774, 2.2699e2, 3.6480e-1, 59, 1.0),
    (20000, 216.650, 5.5293e1, 8.8910e-2, 61, 0.5),
    (32000, 228.490, 8.8906e0, 1.3555e-2, 63, 0.5),
    (47400, 270.650, 1.1022e0, 1.4187e-3, 65, 0.5),
]


@pytest.mark.parametrize("z, T, p_mb, rho, page, p_ulps", US1976_TABLE_I)
def test_us1976_table_I_geometric(z, T, p_mb, rho, page, p_ulps):
    st = us1976(float(z))
    # Held to the printed precision: +-0.0005 K, and half a unit in the 5th significant figure of p and rho
    # (plus 1e-9 relative for binary round-off of the printed decimal).
    assert abs(float(st.temperature_K) - T) <= 0.0005 * (1 + 1e-9), f"T at {z} m (p. {page})"
    p = p_mb * 100.0
    assert abs(float(st.pressure_Pa) - p) <= 2 * p_ulps * half_ulp(p) * (1 + 1e-9), f"p at {z} m (p. {page})"
    assert abs(float(st.density_kgm3) - rho) <= half_ulp(rho) * (1 + 1e-9), f"rho at {z} m (p. {page})"


def test_us1976_vectorised_over_shapes():
    z = np.array([[0.0, 1000.0, 11000.0], [20000.0, 32000.0, 47400.0]])
    st = us1976(z)
    for field in st:
        assert field.shape == z.shape
    flat = [us1976(v) for v in z.ravel()]
    np.testing.assert_allclose(st.density_kgm3.ravel(), [float(s.density_kgm3) for s in flat], rtol=1e-15)


def test_us1976_range_is_enforced():
    with pytest.raises(ValueError):
        us1976(-5001.0)
    with pytest.raises(ValueError):
        us1976(86001.0)
    with pytest.raises(ValueError):
        us1976(np.array([0.0, np.nan]))


def test_us1976_below_sea_level_continues_layer_0():
    # US1976 defines -5 km .. 0 km by the first layer's formula (eq. 33a with L = -6.5 K/km), written out here.
    z = -1000.0
    H = 6356766.0 * z / (6356766.0 + z)
    T = 288.15 - 0.0065 * H
    p = 101325.0 * (288.15 / T) ** (G0 * M0 / (R_STAR * -0.0065))
    st = us1976(z)
    assert float(st.temperature_K) == pytest.approx(T, rel=1e-14)
    assert float(st.pressure_Pa) == pytest.approx(p, rel=1e-12)
    assert float(st.density_kgm3) == pytest.approx(p * M0 / (R_STAR * T), rel=1e-12)


# ---------------------------------------------------------------------------------------------------------------
# Humid air
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("T, p_ref", [(273.16, 611.657), (293.15, 2339.3), (303.15, 4246.9)])
def test_saturation_vapour_pressure_vs_iapws95(T, p_ref):
    # Davis (1992) fit vs IAPWS-95; the fit is quoted as good to ~1e-4 relative over 0-30 degC.
    assert float(saturation_vapour_pressure(T)) == pytest.approx(p_ref, rel=3e-4)


def test_army_standard_metro_density_cipm():
    m = ARMY_STANDARD_METRO
    assert m.temperature_K == pytest.approx(288.15, abs=1e-9)         # 59 degF
    assert m.pressure_Pa == pytest.approx(99991.79, abs=0.01)         # 750 mmHg (conventional mmHg)
    rho = float(cipm2007_density(m.pressure_Pa, m.temperature_K, m.relative_humidity_percent))
    assert rho == pytest.approx(1.2034, rel=1e-3)                     # Sierra: 0.0751 lb/ft^3 = 1.2034 kg/m^3
    rho_station = float(army_standard_metro().station_state().density_kgm3)
    assert rho_station == pytest.approx(rho, rel=1e-12)


# Both forms are evaluated where the brief's claim "< 0.05 % for ballistics purposes" holds: 15-30 degC. (Below
# ~10 degC at 1 atm the real-gas term 1 - Z grows past 5e-4 and the difference reaches 0.06 %: see the report.)
@pytest.mark.parametrize("t_c", [15.0, 20.0, 25.0, 30.0])
@pytest.mark.parametrize("rh", [0.0, 50.0, 100.0])
@pytest.mark.parametrize("p", [90000.0, 101325.0])
def test_cipm_vs_dalton(t_c, rh, p):
    T = t_c + 273.15
    rel = float(cipm2007_density(p, T, rh) / dalton_density(p, T, rh)) - 1.0
    assert rel < 5e-4
    # Lower bound: the CIPM compressibility of air near 1 atm is 1 - Z = 2-4e-4 (second virial coefficient of air,
    # about -8 cm^3/mol at 20 degC); an implementation that dropped Z would sit within ~1e-4 of the ideal-gas form.
    assert rel > 2e-4


def test_humidity_lowers_density():
    dry = float(cipm2007_density(101325.0, 303.15, 0.0))
    wet = float(cipm2007_density(101325.0, 303.15, 100.0))
    # Water (18 g/mol) replacing air (29 g/mol): x_v ~ 0.042 at 30 degC saturation -> about -1.6 %.
    assert wet / dry - 1.0 == pytest.approx(-0.0158, abs=0.001)


# ---------------------------------------------------------------------------------------------------------------
# Speed of sound
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("t_c, rh, a_ref", [
    (0.0, 0.0, 331.45),    # Cramer (1993), dry, 101.325 kPa
    (20.0, 0.0, 343.36),   # Cramer (1993), dry, 101.325 kPa
    (20.0, 50.0, 343.99),  # NPL calculator (Cramer), 50 % RH
])
def test_cramer_published_values(t_c, rh, a_ref):
    a = float(speed_of_sound_humid(t_c + 273.15, 101325.0, rh))
    assert a == pytest.approx(a_ref, abs=0.005 + 1e-9)  # printed to 0.01 m/s


def test_speed_of_sound_outside_cramer_range_is_ideal_mixture_form():
    # 35 degC is outside Cramer's 0-30 degC: the documented fallback a = sqrt(gamma_mix R_d T_v),
    # T_v = T / (1 - 0.378 x_w), gamma_mix = 1 + 1 / ((1 - x_w) 2.5 + x_w 3.04)  (Cv in units of R).
    T, p, rh = 308.15, 101325.0, 60.0
    psv = math.exp(1.2378847e-5 * T * T - 1.9121316e-2 * T + 33.93711047 - 6.3431645e3 / T)
    f = 1.00062 + 3.14e-8 * p + 5.6e-7 * 35.0 ** 2
    xw = 0.6 * f * psv / p
    gamma = 1.0 + 1.0 / ((1.0 - xw) * 2.5 + xw * 3.04)
    expected = math.sqrt(gamma * (R_STAR / M0) * T / (1.0 - (1.0 - 18.01528 / 28.96546) * xw))
    assert float(speed_of_sound_humid(T, p, rh)) == pytest.approx(expected, rel=1e-12)
    # Dry air: exactly the US1976 sqrt(1.4 R T).
    assert float(speed_of_sound_humid(250.0, 50000.0, 0.0)) == pytest.approx(math.sqrt(1.4 * R_STAR / M0 * 250.0),
                                                                            rel=1e-14)


@pytest.mark.parametrize("edge", ["cold", "warm", "low_p"])
@pytest.mark.parametrize("rh", [0.0, 50.0, 100.0])
def test_speed_of_sound_step_at_the_edge_of_cramers_range(edge, rh):
    # The documented step where Cramer's range ends: the ideal mixture lies 0.03-0.14 m/s below Cramer.
    T_in, T_out, p_in, p_out = {
        "cold": (273.15, 273.15 - 1e-9, 90000.0, 90000.0),
        "warm": (303.15, 303.15 + 1e-9, 90000.0, 90000.0),
        "low_p": (288.15, 288.15, 75000.0, 75000.0 - 1e-6),
    }[edge]
    inside = float(speed_of_sound_humid(T_in, p_in, rh))
    outside = float(speed_of_sound_humid(T_out, p_out, rh))
    assert 0.0 < inside - outside < 0.15


# ---------------------------------------------------------------------------------------------------------------
# Atmosphere objects
# ---------------------------------------------------------------------------------------------------------------
def test_standard_atmosphere_hot_path_matches_us1976():
    a = StandardAtmosphere(altitude_m=350.0)
    rng = np.random.default_rng(1)
    z = rng.uniform(-1000.0, 47000.0, 20000)
    rho, c = a.density_and_sound_speed(z)
    st = us1976(z)
    # The 5 m table: linear-interpolation error <= dz^2/8 * |(ln rho)''| ~ 1e-6 away from the layer kinks and
    # <= dz/4 * |jump in (ln rho)'| ~ 4e-5 in the cell containing a kink (here: 11, 20, 32 km geopotential).
    np.testing.assert_allclose(rho, st.density_kgm3, rtol=4e-5)
    np.testing.assert_allclose(c, st.sound_speed_mps, rtol=4e-5)
    near_kink = np.zeros_like(z, dtype=bool)
    for hb in (11000.0, 20000.0, 32000.0, 47000.0):
        near_kink |= np.abs(atm.geometric_to_geopotential(z) - hb) < 10.0
    np.testing.assert_allclose(rho[~near_kink], st.density_kgm3[~near_kink], rtol=1e-6)
    # Shape is preserved, and the table's nodes are the model itself.
    z2 = np.array([[0.0, 5.0], [10.0, 15.0]])
    r2, c2 = a.density_and_sound_speed(z2)
    assert r2.shape == (2, 2) and c2.shape == (2, 2)
    np.testing.assert_allclose(r2, us1976(z2).density_kgm3, rtol=1e-13)


def test_station_with_standard_conditions_reproduces_us1976_pressure():
    # Station at 1500 m with exactly the US1976 p and T there, dry: away from the station, T must follow the
    # standard lapse and p hydrostatics, i.e. reproduce US1976 itself (to round-off), on both sides.
    z0 = 1500.0
    s0 = us1976(z0)
    st = StationAtmosphere(z0, float(s0.pressure_Pa), float(s0.temperature_K), 0.0)
    z = np.array([0.0, 500.0, 1500.0, 3000.0, 11000.0, 25000.0])
    got, ref = st.state(z), us1976(z)
    np.testing.assert_allclose(got.temperature_K, ref.temperature_K, rtol=1e-13)
    np.testing.assert_allclose(got.pressure_Pa, ref.pressure_Pa, rtol=1e-11)
    # Density differs only by CIPM's real-gas Z and M_a vs the ideal gas of US1976: < 0.05 %.
    np.testing.assert_allclose(got.density_kgm3, ref.density_kgm3, rtol=5e-4)


def test_station_hot_weather_lapse_and_hydrostatics():
    # 35 degC, 960 hPa at 400 m (a hot day): check T lapse and p against an independent quadrature of
    # d ln p / dH = -g0 M0 / (R* T(H)) with T(H) = T_station - 0.0065 (H - H_station) (troposphere).
    z0, p0, T0 = 400.0, 96000.0, 308.15
    st = StationAtmosphere(z0, p0, T0, 40.0)
    R0 = 6356766.0
    H0 = R0 * z0 / (R0 + z0)
    for z in (0.0, 200.0, 1400.0, 5000.0):
        H = R0 * z / (R0 + z)
        T_expected = T0 - 0.0065 * (H - H0)
        integral, _ = quad(lambda h: 1.0 / (T0 - 0.0065 * (h - H0)), H0, H)
        p_expected = p0 * math.exp(-G0 * M0 / R_STAR * integral)
        s = st.state(z)
        assert float(s.temperature_K) == pytest.approx(T_expected, abs=1e-9)
        assert float(s.pressure_Pa) == pytest.approx(p_expected, rel=1e-10)
    # Humidity held at the station value: the station density is CIPM-2007 of the station inputs.
    assert float(st.station_state().density_kgm3) == pytest.approx(float(cipm2007_density(p0, T0, 40.0)), rel=1e-13)
    # Hot path agrees with the exact evaluation near the station.
    z = np.linspace(300.0, 2500.0, 1001)
    rho, a = st.density_and_sound_speed(z)
    np.testing.assert_allclose(rho, st.state(z).density_kgm3, rtol=1e-6)
    # (Cramer/virtual-temperature switch at 30 degC lies in this range: the table follows it within one cell.)
    np.testing.assert_allclose(a, st.state(z).sound_speed_mps, rtol=4e-4)


def test_station_stratosphere_stays_dry_and_finite():
    # 30 degC, 100 % RH at the station: a constant RH would give a vapour "mole fraction" > 1 near 50 km.
    st = StationAtmosphere(0.0, 101325.0, 303.15, 100.0)
    s = st.state(np.array([11000.0, 30000.0, 50000.0, 80000.0]))
    assert np.all(np.isfinite(s.density_kgm3)) and np.all(s.density_kgm3 > 0)
    # Above the tropopause the vapour fraction is frozen at its tropopause value: there T = 303.15 - 71.5 = 231.65 K,
    # p_sv(231.65 K) ~ 19 Pa over water, p ~ 2.4e4 Pa, so x_v ~ 8e-4 and rho is 0.378 x_v ~ 3e-4 below dry air.
    st_dry = StationAtmosphere(0.0, 101325.0, 303.15, 0.0).state(np.array([30000.0, 50000.0]))
    rel = s.density_kgm3[1:3] / st_dry.density_kgm3 - 1.0
    assert np.all(rel < 0.0) and np.all(rel > -5e-4)


def test_from_sea_level_pressure_qnh_convention():
    st = StationAtmosphere.from_sea_level_pressure(1000.0, 101325.0, 281.65, 0.0)
    assert st.pressure_Pa == pytest.approx(float(us1976(1000.0).pressure_Pa), rel=1e-13)
    st2 = StationAtmosphere.from_sea_level_pressure(1000.0, 102000.0, 281.65, 0.0)
    assert st2.pressure_Pa / st.pressure_Pa == pytest.approx(102000.0 / 101325.0, rel=1e-13)


def _us1976_profile(z_nodes, rh=0.0):
    s = us1976(z_nodes)
    return ProfileAtmosphere(z_nodes, s.temperature_K, s.pressure_Pa, np.full(len(z_nodes), rh))


def test_profile_round_trip_between_nodes():
    dz = 500.0
    # A level at the tropopause (11 km geopotential = 11 019 m geometric), as any real sounding reports: across an
    # unreported lapse-rate kink linear T interpolation would be off by up to |dL| dz / 4 = 0.8 K.
    tropopause = float(atm.geopotential_to_geometric(11000.0))
    nodes = np.sort(np.append(np.arange(0.0, 20000.0 + dz, dz), tropopause))
    prof = _us1976_profile(nodes)
    mid = 0.5 * (nodes[:-1] + nodes[1:])
    got = prof.state(mid)
    ref = us1976(mid)
    # Log-linear p between nodes: error <= dz^2/8 * g0 M0 |L| / (R* T^2) = 3.1e4 * 0.0342 * 0.0065 / 216.65^2 ~ 1.5e-4
    # in the troposphere, 0 in the isothermal layer; T linear: the lapse is linear in H, nearly so in z.
    np.testing.assert_allclose(got.pressure_Pa, ref.pressure_Pa, rtol=1.5e-4)
    np.testing.assert_allclose(got.temperature_K, ref.temperature_K, atol=2e-3)
    # Density: interpolation error above + CIPM's Z and molar mass vs the ideal gas of US1976 (< 0.05 %).
    np.testing.assert_allclose(got.density_kgm3, ref.density_kgm3, rtol=1.5e-4 + 5e-4)
    # With the same CIPM density law on the US1976 (p, T), only the interpolation error remains.
    ideal = cipm2007_density(ref.pressure_Pa, ref.temperature_K, 0.0)
    np.testing.assert_allclose(got.density_kgm3, ideal, rtol=1.5e-4 + 1e-5)
    # At the nodes the profile is exact.
    at_nodes = prof.state(nodes)
    np.testing.assert_allclose(at_nodes.pressure_Pa, us1976(nodes).pressure_Pa, rtol=1e-13)


def test_profile_extends_with_standard_lapse_beyond_its_ends():
    nodes = np.arange(500.0, 8000.0 + 1.0, 500.0)
    prof = _us1976_profile(nodes)
    z = np.array([0.0, 200.0, 10000.0, 15000.0, 30000.0])   # below, and above (across the tropopause)
    got, ref = prof.state(z), us1976(z)
    np.testing.assert_allclose(got.temperature_K, ref.temperature_K, rtol=1e-12)
    np.testing.assert_allclose(got.pressure_Pa, ref.pressure_Pa, rtol=1e-10)


def test_profile_validation_names_the_column():
    good = dict(height_m=[0.0, 100.0, 200.0], temperature_K=[288.0, 287.0, 286.0],
                pressure_Pa=[101325.0, 100130.0, 98950.0], relative_humidity_percent=[50.0, 50.0, 50.0])
    ProfileAtmosphere(**good)
    with pytest.raises(ValueError, match="height_m"):
        ProfileAtmosphere(**{**good, "height_m": [0.0, 100.0, 100.0]})
    with pytest.raises(ValueError, match="humidity_pct"):
        ProfileAtmosphere(**{**good, "relative_humidity_percent": [50.0, 150.0, 50.0]})
    with pytest.raises(ValueError, match="pressure_Pa"):
        ProfileAtmosphere(**{**good, "pressure_Pa": [101325.0, 102000.0, 98950.0]})
    with pytest.raises(ValueError, match="temperature_K"):
        ProfileAtmosphere(**{**good, "temperature_K": [288.0, float("nan"), 286.0]})


def test_example_radiosonde_csv():
    prof = read_profile_csv(EXAMPLE_CSV)
    assert prof.has_wind and prof.wind_speed_mps.shape == prof.height_m.shape == prof.wind_from_deg.shape
    assert prof.height_m[0] == 0.0 and prof.height_m[-1] == 20000.0
    # As its header states: US1976 + 5 K at every level, and hydrostatic pressure of that temperature.
    np.testing.assert_allclose(prof.temperature_K, us1976(prof.height_m).temperature_K + 5.0, atol=6e-4)
    warm = StationAtmosphere(0.0, 101325.0, 293.15, 0.0)
    np.testing.assert_allclose(prof.pressure_Pa, warm.state(prof.height_m).pressure_Pa, rtol=1e-6)
    # Warmer than standard at equal sea-level pressure: thinner air at the surface, denser aloft.
    z = np.array([0.0, 15000.0])
    assert np.all((prof.state(z).density_kgm3 < us1976(z).density_kgm3) == [True, False])


def test_constant_atmosphere():
    c = ConstantAtmosphere(1.2, 340.0)
    z = np.array([[-100.0, 0.0, 5000.0]])
    rho, a = c.density_and_sound_speed(z)
    assert rho.shape == z.shape and np.all(rho == 1.2) and np.all(a == 340.0)
    st = c.state(z)
    # Reported T and p are those of a dry ideal gas with that density and speed of sound.
    assert np.allclose(np.sqrt(1.4 * (R_STAR / M0) * st.temperature_K), 340.0, rtol=1e-13)
    assert np.allclose(st.pressure_Pa / ((R_STAR / M0) * st.temperature_K), 1.2, rtol=1e-13)
    assert ConstantAtmosphere(1.0).sound_speed_mps == pytest.approx(340.294, abs=0.0005)
    with pytest.raises(ValueError):
        ConstantAtmosphere(-1.0)


def test_describe_is_a_short_string():
    for a in (StandardAtmosphere(), army_standard_metro(), ConstantAtmosphere(1.0), read_profile_csv(EXAMPLE_CSV)):
        text = a.describe()
        assert isinstance(text, str) and 10 < len(text) < 400


# ---------------------------------------------------------------------------------------------------------------
# The [atmosphere] table parser
# ---------------------------------------------------------------------------------------------------------------
SRC = "case.toml"


def test_parser_default_is_standard():
    assert isinstance(atmosphere_from_table({}, SRC), StandardAtmosphere)
    a = atmosphere_from_table({"altitude": "1000 ft"}, SRC)
    assert isinstance(a, StandardAtmosphere) and a.altitude_m == pytest.approx(304.8)


def test_parser_station_with_units():
    a = atmosphere_from_table({"altitude": "300 m", "pressure": "29.92 inHg", "temperature": "59 degF",
                               "humidity": "40 %"}, SRC)
    assert isinstance(a, StationAtmosphere)
    assert a.pressure_Pa == pytest.approx(101320.75, abs=0.01)   # 29.92 inHg (32 degF mercury)
    assert a.temperature_K == pytest.approx(288.15)
    assert a.relative_humidity_percent == 40.0
    b = atmosphere_from_table({"pressure": "750 mmHg", "temperature": "15 degC", "humidity": 78}, SRC)
    assert float(b.station_state().density_kgm3) == pytest.approx(1.2034, rel=1e-3)


def test_parser_constant_and_metro():
    c = atmosphere_from_table({"density": "1.2 kg/m^3"}, SRC)
    assert isinstance(c, ConstantAtmosphere) and c.density_kgm3 == 1.2
    c2 = atmosphere_from_table({"model": "constant", "density": "0.0751 lb/ft^3", "speed_of_sound": "1120.27 ft/s"},
                               SRC)
    assert c2.density_kgm3 == pytest.approx(1.20299, abs=1e-5) and c2.sound_speed_mps == pytest.approx(341.458, abs=1e-3)
    m = atmosphere_from_table({"model": "metro"}, SRC)
    assert isinstance(m, StationAtmosphere) and m.pressure_Pa == pytest.approx(ARMY_STANDARD_METRO.pressure_Pa)


def test_parser_profile_relative_to_file(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "sonde.csv").write_text(EXAMPLE_CSV.read_text())
    a = atmosphere_from_table({"profile": "data/sonde.csv", "altitude": "250 m"}, str(tmp_path / "shot.toml"))
    assert isinstance(a, ProfileAtmosphere) and a.altitude_m == 250.0 and a.has_wind
    with pytest.raises(InputError) as e:
        atmosphere_from_table({"profile": "data/missing.csv"}, str(tmp_path / "shot.toml"))
    assert e.value.field == "atmosphere.profile"


def test_parser_profile_csv_errors_name_column(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text("# comment\nheight_m,temperature_K,pressure_Pa,humidity_pct\n0,288,101325,50\n0,287,100000,50\n")
    with pytest.raises(InputError) as e:
        atmosphere_from_table({"profile": "bad.csv"}, str(tmp_path / "s.toml"))
    assert e.value.field == "height_m" and e.value.source == str(f)
    f.write_text("height_m,temperature_K,pressure_Pa,humidity_pct\n0,288,101325,50\n100,abc,100000,50\n")
    with pytest.raises(InputError) as e:
        read_profile_csv(f)
    assert e.value.field == "temperature_K (line 3)"
    f.write_text("height_m,temp,pressure_Pa,humidity_pct\n0,288,101325,50\n")
    with pytest.raises(InputError) as e:
        read_profile_csv(f)
    assert e.value.field.startswith("header")


@pytest.mark.parametrize("table, field", [
    ({"pressure": 1013.25}, "atmosphere.pressure"),                        # bare number where a unit is needed
    ({"temperature": 15}, "atmosphere.temperature"),
    ({"altitude": 300}, "atmosphere.altitude"),
    ({"pressure": "1013.25 hPa", "wind": "3 m/s"}, "atmosphere.wind"),    # unknown key
    ({"temperature": float("nan")}, "atmosphere.temperature"),            # NaN (TOML nan)
    ({"pressure": "nan hPa"}, "atmosphere.pressure"),
    ({"humidity": float("nan")}, "atmosphere.humidity"),
    ({"humidity": 150}, "atmosphere.humidity"),                           # outside 0-100
    ({"humidity": "-5 %"}, "atmosphere.humidity"),
    ({"pressure": "-10 hPa"}, "atmosphere.pressure"),                     # negative
    ({"density": "-1.2 kg/m^3"}, "atmosphere.density"),
    ({"density": "1.2 m/s"}, "atmosphere.density"),                       # wrong dimension
    ({"temperature": "warm"}, "atmosphere.temperature"),                  # unparseable
    ({"temperature": "-300 degC"}, "atmosphere.temperature"),             # below absolute zero
    ({"model": "isa"}, "atmosphere.model"),
    ({"density": "1.2 kg/m^3", "pressure": "1000 hPa"}, "atmosphere.pressure"),  # contradicts model constant
    ({"model": "metro", "temperature": "20 degC"}, "atmosphere.temperature"),
    ({"speed_of_sound": "340 m/s"}, "atmosphere.speed_of_sound"),          # only with a constant atmosphere
    ({"model": "station", "temperature": "20 degC"}, "atmosphere.pressure"),
    ({"altitude": "200 km"}, "atmosphere.altitude"),
])
def test_parser_errors_name_the_field(table, field):
    with pytest.raises(InputError) as e:
        atmosphere_from_table(table, SRC)
    assert e.value.field == field
    assert e.value.source == SRC
    assert f"field '{field}'" in str(e.value)
