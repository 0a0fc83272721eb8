"""Physical constants and angle units, written once: standard gravity, Earth's rotation rate, and the angle units the
inputs name (degree, minute of angle, milliradian, NATO mil) in radians. Imports nothing from the package."""
import math

G0 = 9.80665                 # m/s^2, standard gravity (also defines the geopotential metre)
OMEGA_EARTH = 7.292115e-5    # rad/s, Earth's rotation rate (IERS)

DEG = math.pi / 180
MOA = math.pi / (180 * 60)
MRAD = 1e-3
NATO_MIL = 2 * math.pi / 6400
