# A different, real-looking SPMSM: a 1 kW, 3000 r/min, 8-pole servo motor on
# a 320 V DC link (values typical of catalogue servo motors of this size).
# Every name is a public parameter name of spmsm; the rest keep the paper's.
P_N: 1000        # W
n_N: 3000        # r/min
f_N: 200         # Hz  (4 pole pairs at 3000 r/min)
p: 4
Rs: 1.1          # ohm
Ld: 4.6e-3       # H
Lq: 4.6e-3       # H
psi_f: 0.085     # Wb
J: 0.00035       # kg m^2 (motor and a light load)
B: 0.0002        # N m s/rad
Vdc: 320         # V
# Not set, so they follow the motor: n_ref = n_N = 3000 r/min, T_load = the
# rated torque 9550 * 1.0 / 3000 = 3.18 N m, iq_max = 2 x rated current
# = 12.5 A, and the manual gains = the paper's manual-to-matched ratios.
