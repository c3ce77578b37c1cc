"""Reference data from an independent FE code: ROSS 3.0.0 (ross-rotordynamics on PyPI)
on a damped two-disk rotor, written to ross_two_disk.json beside this file.

Not run by the tests (they read the JSON; ROSS pulls in CoolProp, pandas, plotly):
regenerate with ROSS in a venv of its own,

    python3.12 -m venv /tmp/ross && /tmp/ross/bin/pip install ross-rotordynamics==3.0.0
    /tmp/ross/bin/python test/data/ross_two_disk.py

The rotor: six steel elements of 0.25 m, 50 mm solid; disks 280/50 mm, 70 mm wide at
nodes 2 and 4; bearings kxx = kyy = 1e6 N/m, cxx = cyy = 100 N s/m at nodes 0 and 6
(Timoshenko elements with rotary inertia and gyroscopics, Cowper's shear factor).
"""
import json
import os

import numpy as np
import ross as rs

RHO, E, G = 7810.0, 211e9, 81.2e9
L, OD, N_EL = 0.25, 0.05, 6
DISK = dict(width=0.07, i_d=0.05, o_d=0.28)
K, C = 1e6, 100.0
SPEEDS = [0.0, 500.0, 1000.0]               # [rad/s]: the modal analyses
UNBALANCE = dict(node=2, magnitude=1e-4, phase=0.0)   # [kg m], [rad]
UNBALANCE_SPEEDS = [200.0, 400.0, 600.0, 800.0]        # [rad/s]
NODES = [0, 2, 4, 6]


def build():
    steel = rs.Material(name='steel_ref', rho=RHO, E=E, G_s=G)
    shaft = [rs.ShaftElement(L=L, idl=0.0, odl=OD, material=steel, shear_effects=True,
                             rotary_inertia=True, gyroscopic=True) for _ in range(N_EL)]
    disks = [rs.DiskElement.from_geometry(n=n, material=steel, **DISK) for n in (2, 4)]
    bearings = [rs.BearingElement(n=n, kxx=K, kyy=K, cxx=C, cyy=C) for n in (0, N_EL)]
    return rs.Rotor(shaft, disks, bearings), disks


def main():
    rotor, disks = build()
    out = {'code': 'ROSS %s' % rs.__version__, 'rho': RHO, 'E': E, 'G': G, 'L': L, 'od': OD,
           'n_elements': N_EL, 'k': K, 'c': C,
           'disks': [{'node': d.n, 'mass': float(d.m), 'Ip': float(d.Ip), 'It': float(d.Id)}
                     for d in disks], 'modal': [], 'unbalance': UNBALANCE}
    for sp in SPEEDS:
        m = rotor.run_modal(sp, num_modes=24)
        # ROSS has 6 DOF per node: its axial and torsional modes have no whirl
        lat = [j for j, w in enumerate(m.whirl_direction()) if w in ('Forward', 'Backward')][:8]
        out['modal'].append({'speed_rad_s': sp, 'wd': [float(m.wd[j]) for j in lat],
                             'wn': [float(m.wn[j]) for j in lat],
                             'log_dec': [float(m.log_dec[j]) for j in lat],
                             'whirl': [str(m.whirl_direction()[j]).lower() for j in lat]})
    cs = rotor.run_critical_speed(speed_range=(1.0, 3000.0), num_modes=24, rtol=1e-6)
    out['critical'] = {'wd_rad_s': [float(x) for x in np.atleast_1d(cs.wd())],
                       'whirl': [str(x).lower() for x in np.atleast_1d(cs.whirl_direction)]}
    fr = rotor.run_unbalance_response(UNBALANCE['node'], UNBALANCE['magnitude'],
                                      UNBALANCE['phase'], speed_range=np.array(UNBALANCE_SPEEDS))
    dof = rotor.number_dof                   # per node: x, y, z, alpha, beta, theta
    resp = {}
    for n in NODES:
        for j, name in ((0, 'x'), (1, 'y')):
            q = np.asarray(fr.forced_resp)[dof * n + j]
            resp['%d%s' % (n, name)] = {'re': [float(v) for v in q.real],
                                        'im': [float(v) for v in q.imag]}
    out['unbalance']['speeds_rad_s'] = UNBALANCE_SPEEDS
    out['unbalance']['response'] = resp
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'ross_two_disk.json')
    with open(path, 'w') as f:
        json.dump(out, f, indent=1)
    print('wrote', path)


if __name__ == '__main__':
    main()
