"""Physical constants, each with its source.

The paper rounds several of these (``c = 3e8``, ``k_B = 1.38e-23``); the project uses the
exact or conventional values below and the budget module reports what the rounding changes.
"""

# --- defined exactly by the SI (BIPM SI Brochure, 9th edition, 2019) ---
C_M_PER_S = 299_792_458.0  # speed of light, exact (CGPM 1983)
BOLTZMANN_J_PER_K = 1.380_649e-23  # Boltzmann constant, exact (CGPM 2018)

# --- Earth, IERS Conventions (2010), Technical Note 36, Table 1.1 ---
GM_EARTH_M3_PER_S2 = 3.986_004_418e14  # geocentric gravitational constant (TCG-compatible)
R_EARTH_EQ_M = 6_378_136.6  # equatorial radius a_E
J2_EARTH = 1.082_635_9e-3  # dynamical form factor J2
OMEGA_EARTH_RAD_PER_S = 7.292_115e-5  # nominal mean angular velocity of the Earth

# --- Sun and astronomical unit ---
AU_M = 149_597_870_700.0  # IAU 2012 Resolution B2
GM_SUN_M3_PER_S2 = 1.327_124_400_41e20  # IAU 2015 Resolution B3 nominal (TDB-compatible)

# --- time ---
SECONDS_PER_DAY = 86_400.0
JD_J2000 = 2_451_545.0  # Julian date of J2000.0 (2000-01-01T12:00:00 TT)

# --- relativity and the truth's solar system (rings_payload.emulator.lighttime_truth) ---
L_G = 6.969_290_134e-10  # 1 - d(TT)/d(TCG), IAU 2000 Resolution B1.9 (defining constant)
GM_EARTH_TDB_M3_PER_S2 = 3.986_004_356e14  # TDB-compatible, IERS Conventions (2010) Table 1.1
# DE421 (Folkner, Williams & Boggs 2008, JPL IOM 343R-08-003): the Moon from GM(Earth+Moon)
# = 403 503.236 km^3/s^2 and the mass ratio 81.300 569; the Jupiter system's GM
GM_MOON_M3_PER_S2 = 4.902_800_1e12
GM_JUPITER_SYSTEM_M3_PER_S2 = 1.267_127_648e17
R_SUN_M = 6.957e8  # nominal solar radius, IAU 2015 Resolution B3

# --- propagation media (rings_payload.emulator.media) ---
# group delay of a cold plasma, 40.308 TEC / (c f^2): K = e^2 / (8 pi^2 eps0 m_e) in m^3/s^2,
# from CODATA 2018 e, eps0, m_e (first order in 1/f^2; IERS Conventions (2010) eq. 9.16)
K_PLASMA_M3_PER_S2 = 40.308_193
TECU_PER_M2 = 1e16  # 1 TEC unit: 1e16 electrons per square metre of column
