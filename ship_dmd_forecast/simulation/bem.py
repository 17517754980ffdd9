# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Linear boundary-element hydrodynamics of the 5415M hull: the committed table and its maker.

The table ``data/dtmb5415m_bem.json`` holds, on the panel mesh of the simulator's own hull
(:func:`.hydrostatics.panel_mesh`, 1584 panels, port-starboard symmetry, a 412-panel lid on
the inner free surface against irregular frequencies), the zero-speed deep-water added mass
and radiation damping (6 x 6, about the centre of gravity, including the infinite-frequency
added mass) and the Froude-Krylov and diffraction excitation (6 components per unit wave
amplitude) for 13 headings 0..180 deg; the others follow from port-starboard symmetry.
It is computed with capytaine 3.0 (Ancellin & Dias 2019, J Open Source Software 4(36):1341),
a data-generation tool only: ``make hydro`` (``python -m ship_dmd_forecast.simulation.bem``)
rewrites the table; the simulator and the tests only read it.

The same command computes a floating hemisphere of radius 10 m (``data/hemisphere_bem.json``)
whose limits have closed forms, the check that the solver and the post-processing conventions
are right (see ``test/test_hydro.py``):

* heave added mass at infinite frequency (free surface ``phi = 0``: the body and its image
  form a whole sphere in translation) ``A33 = rho pi a^3 / 3``, and the same value for surge
  at zero frequency (rigid free surface); e.g. Hulme (1982, J Fluid Mech 121:443-463), whose
  tabulated curves tend to 0.5 in the units of the displaced mass;
* the Haskind relation for a body in deep water (Newman 1977, *Marine Hydrodynamics*,
  sect. 6.19) ``B_jj = omega k / (4 pi rho g^2) int |X_j(beta)|^2 d beta``, which for heave of
  an axisymmetric body is ``B33 = omega k |X3|^2 / (2 rho g^2)``;
* the long-wave heave excitation ``X3 -> rho g A_wp``.

Conventions
-----------
Time factor ``exp(-i omega t)``, incident elevation ``exp(i k (x cos beta + y sin beta))``
per unit amplitude, ``beta`` the direction the waves travel to (0 = following, 180 = head
seas): the same as :mod:`.waves`, so a coefficient ``X`` multiplies ``exp(i theta)`` of a
component. Axes x forward, y to port, z up (REP 103), rotations about the centre of gravity.

What is left out
----------------
The table is zero-speed. At Fr 0.33 the simulator takes the excitation at the wave frequency
and the radiation coefficients at the absolute encounter frequency, the usual practice
for zero-speed panel codes. A forward-speed BEM (Rankine-source or a Green function with
forward speed, e.g. the Salvesen-Tuck-Faltinsen corrections in strip form) would add the
speed-dependent cross terms (``U/omega_e`` terms in heave-pitch and sway-yaw coupling, which
shift the pitch damping and the heave-pitch phase), a forward-speed correction of the
excitation (the m-terms of the steady flow) and the lift damping of roll at speed (here
supplied by Ikeda's lift component in :mod:`.dtmb5415m`); in following and
stern-quartering seas with ``omega_e`` near 0 the zero-speed radiation coefficients are
least reliable.

"""
import argparse
import json
import math
from pathlib import Path
import sys
import time

import numpy as np

from . import hydrostatics as hs
from .waves import G_STANDARD

DATA_DIR = Path(__file__).resolve().parent / 'data'
TABLE_PATH = DATA_DIR / 'dtmb5415m_bem.json'
HEMISPHERE_PATH = DATA_DIR / 'hemisphere_bem.json'

#: Radiation and excitation frequencies [rad/s]: dense over the encounter band (0 to 0.45
#: rad/s in the bag's sea) and the wave band around the peak (0.68 rad/s), up to the mesh's
#: resolution limit (about 6 panels per wave length at 2.0 rad/s).
OMEGAS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.8,
          0.9, 1.0, 1.1, 1.2, 1.35, 1.5, 1.65, 1.8, 2.0)
HEADINGS_DEG = tuple(range(0, 181, 15))
MESH = {'n_length': 72, 'n_girth': 11}
DOFS = ('Surge', 'Sway', 'Heave', 'Roll', 'Pitch', 'Yaw')
#: Sign of each DOF's excitation under the port-starboard mirror ``beta -> -beta``.
MIRROR = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])

HEMISPHERE_RADIUS = 10.0
HEMISPHERE_KA = (0.1, 0.25, 0.5, 1.0, 1.5, 2.0)


def _complex_pairs(z):
    """Return ``[re, im]`` nested lists of a complex array (JSON has no complex)."""
    z = np.asarray(z)
    return np.stack([z.real, z.imag], axis=-1).tolist()


def _round(obj, digits=7):
    """Round floats in nested lists for a compact, stable JSON file."""
    if isinstance(obj, float):
        return float('%.*g' % (digits, obj))
    if isinstance(obj, list):
        return [_round(o, digits) for o in obj]
    if isinstance(obj, dict):
        return {k: _round(v, digits) for k, v in obj.items()}
    return obj


def _capytaine():
    try:
        import capytaine
    except ImportError as exc:  # pragma: no cover - data-generation extra
        raise SystemExit('make hydro needs capytaine: pip install capytaine==3.0.0 '
                         '(extra "hydro")') from exc
    return capytaine


def _solve(cpt, body, omegas, headings_rad):
    """Solve radiation (all DOFs) and diffraction problems and assemble the dataset."""
    solver = cpt.BEMSolver()
    problems = []
    for w in omegas:
        problems += [cpt.RadiationProblem(body=body, omega=w, radiating_dof=d, rho=hs.RHO,
                                          g=G_STANDARD) for d in body.dofs]
        if np.isfinite(w) and w > 0.0 and len(headings_rad):
            problems += [cpt.DiffractionProblem(body=body, omega=w, wave_direction=b,
                                                rho=hs.RHO, g=G_STANDARD)
                         for b in headings_rad]
    results = solver.solve_all(problems, progress_bar=False)
    return cpt.assemble_dataset(results)


def compute_5415m_table():
    """
    Compute the 5415M table with capytaine (minutes on one core).

    Returns
    -------
    dict
        The JSON-ready table (see the module docstring).

    """
    cpt = _capytaine()
    h = hs.hull()
    vertices, faces = hs.panel_mesh(**MESH)
    n_half = vertices.shape[0] // 2
    half = cpt.Mesh(vertices[:n_half], faces[:faces.shape[0] // 2])
    mesh = cpt.ReflectionSymmetricMesh(half, plane='xOz')
    lid = mesh.generate_lid(z=0.0)
    cog = (0.0, 0.0, h['kg'] - hs.DRAUGHT)
    body = cpt.FloatingBody(mesh=mesh, lid_mesh=lid,
                            dofs=cpt.rigid_body_dofs(rotation_center=cog),
                            center_of_mass=cog, mass=h['mass'])
    hyd = body.compute_hydrostatics(rho=hs.RHO, g=G_STANDARD)
    start = time.perf_counter()
    ds = _solve(cpt, body, list(OMEGAS) + [np.inf], np.radians(HEADINGS_DEG))
    elapsed = time.perf_counter() - start
    sel = {'influenced_dof': list(DOFS), 'radiating_dof': list(DOFS)}
    am = ds['added_mass'].sel(**sel)
    bd = ds['radiation_damping'].sel(**sel)
    fin = [float(w) for w in ds['omega'].values if np.isfinite(w)]
    exc = ds['excitation_force'].sel(omega=fin, influenced_dof=list(DOFS))
    fk = ds['Froude_Krylov_force'].sel(omega=fin, influenced_dof=list(DOFS))
    exc = exc.transpose('wave_direction', 'omega', 'influenced_dof').values
    fk = fk.transpose('wave_direction', 'omega', 'influenced_dof').values
    return _round({
        'description': '5415M parametric hull, zero-speed linear BEM (capytaine), deep water; '
                       'added mass [kg, kg m, kg m^2], damping [per rad/s], excitation per '
                       'unit amplitude [N/m, N m/m], rotations about the centre of gravity',
        'capytaine_version': cpt.__version__, 'rho': hs.RHO, 'g': G_STANDARD,
        'mesh': dict(MESH, hull_panels=int(mesh.nb_faces), lid_panels=int(lid.nb_faces)),
        'solve_time_s': elapsed,
        'rotation_center_m': list(cog), 'dofs': list(DOFS),
        'omega_rad_s': fin, 'heading_deg': [float(b) for b in HEADINGS_DEG],
        'added_mass': am.sel(omega=fin).values.tolist(),
        'radiation_damping': bd.sel(omega=fin).values.tolist(),
        'added_mass_infinite_frequency': am.sel(omega=np.inf).values.tolist(),
        'excitation': _complex_pairs(exc), 'froude_krylov': _complex_pairs(fk),
        'hydrostatics': {
            'mesh_volume_m3': float(hyd['disp_volume']),
            'mesh_kb_m': float(hyd['center_of_buoyancy'][2]) + hs.DRAUGHT,
            'mesh_bm_m': float(hyd['transversal_metacentric_radius']),
            'mesh_waterplane_area_m2': float(hyd['waterplane_area']),
            'hull_volume_m3': h['volume'], 'hull_kb_m': h['kb'], 'hull_bm_m': h['bm'],
            'hull_km_m': h['km'], 'kg_m': h['kg'], 'gm_m': h['gm'],
            'stiffness': np.asarray(hyd['hydrostatic_stiffness']).tolist()},
    })


def compute_hemisphere_table():
    """
    Compute the closed-form check case: a floating hemisphere of radius 10 m.

    Returns
    -------
    dict
        Heave and surge added mass and damping at ``k a`` in :data:`HEMISPHERE_KA`, at zero
        and infinite frequency, and the heave excitation at 0 deg.

    """
    cpt = _capytaine()
    a = HEMISPHERE_RADIUS
    sphere = cpt.mesh_sphere(radius=a, center=(0.0, 0.0, 0.0), resolution=(40, 80))
    hull = sphere.immersed_part()
    lid = hull.generate_lid(z=0.0)
    body = cpt.FloatingBody(mesh=hull, lid_mesh=lid,
                            dofs=cpt.rigid_body_dofs(only=['Surge', 'Heave'],
                                                     rotation_center=(0.0, 0.0, 0.0)))
    omegas = [math.sqrt(G_STANDARD * ka / a) for ka in HEMISPHERE_KA]
    ds = _solve(cpt, body, [0.0] + omegas + [np.inf], [0.0])
    am, bd = ds['added_mass'], ds['radiation_damping']
    x3 = ds['excitation_force'].sel(omega=omegas, influenced_dof='Heave',
                                    wave_direction=0.0).values
    return _round({
        'description': 'floating hemisphere, capytaine, deep water, rho %g' % hs.RHO,
        'capytaine_version': cpt.__version__, 'rho': hs.RHO, 'g': G_STANDARD, 'radius_m': a,
        'hull_panels': int(hull.nb_faces), 'lid_panels': int(lid.nb_faces),
        'ka': list(HEMISPHERE_KA), 'omega_rad_s': omegas,
        'a33': [float(am.sel(omega=w, influenced_dof='Heave', radiating_dof='Heave'))
                for w in omegas],
        'b33': [float(bd.sel(omega=w, influenced_dof='Heave', radiating_dof='Heave'))
                for w in omegas],
        'a11': [float(am.sel(omega=w, influenced_dof='Surge', radiating_dof='Surge'))
                for w in omegas],
        'a33_zero': float(am.sel(omega=0.0, influenced_dof='Heave', radiating_dof='Heave')),
        'a33_infinite': float(am.sel(omega=np.inf, influenced_dof='Heave',
                                     radiating_dof='Heave')),
        'a11_zero': float(am.sel(omega=0.0, influenced_dof='Surge', radiating_dof='Surge')),
        'a11_infinite': float(am.sel(omega=np.inf, influenced_dof='Surge',
                                     radiating_dof='Surge')),
        'x3': _complex_pairs(x3),
        'mesh_volume_m3': float(hull.volume),
        'mesh_waterplane_area_m2': float(body.waterplane_area),
    })


class BemTable:
    """
    Interpolation in the committed 5415M table.

    Parameters
    ----------
    path : str or Path, optional
        Table file (default :data:`TABLE_PATH`).

    """

    def __init__(self, path=TABLE_PATH):
        """Read the table."""
        d = json.loads(Path(path).read_text())
        self.data = d
        self.omegas = np.asarray(d['omega_rad_s'])
        self.headings = np.radians(d['heading_deg'])
        self.added_mass = np.asarray(d['added_mass'])
        self.damping = np.asarray(d['radiation_damping'])
        self.added_mass_inf = np.asarray(d['added_mass_infinite_frequency'])
        e = np.asarray(d['excitation'])
        self.excitation_table = e[..., 0] + 1j * e[..., 1]
        f = np.asarray(d['froude_krylov'])
        self.froude_krylov_table = f[..., 0] + 1j * f[..., 1]

    def radiation(self, omega):
        """
        Return the added mass and damping at the absolute frequencies ``|omega|``.

        Linear in ``omega`` on the table; below its first frequency the first value is held;
        above its last, linear in ``1 / omega`` towards the infinite-frequency added mass and
        zero damping.

        Parameters
        ----------
        omega : array_like, shape (n,)
            Frequencies [rad/s] (the sign is ignored).

        Returns
        -------
        a, b : ndarray, shape (n, 6, 6)
            Added mass [kg, kg m, kg m^2] and damping [N s/m, N s, N m s].

        """
        w = np.abs(np.atleast_1d(np.asarray(omega, dtype=float)))
        wt = self.omegas
        lo = np.clip(w, wt[0], wt[-1])
        a = np.empty((w.size, 6, 6))
        b = np.empty((w.size, 6, 6))
        for i in range(6):
            for j in range(6):
                a[:, i, j] = np.interp(lo, wt, self.added_mass[:, i, j])
                b[:, i, j] = np.interp(lo, wt, self.damping[:, i, j])
        high = w > wt[-1]
        if np.any(high):
            f = (wt[-1] / w[high])[:, None, None]   # 1 at the table end, 0 at infinity
            a[high] = f * self.added_mass[-1] + (1.0 - f) * self.added_mass_inf
            b[high] = f * self.damping[-1]
        return a, b

    def _interp(self, table, omega, heading):
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        beta = np.atleast_1d(np.asarray(heading, dtype=float)) * np.ones_like(w)
        beta = np.mod(beta, 2.0 * math.pi)
        mirror = beta > math.pi
        beta = np.where(mirror, 2.0 * math.pi - beta, beta)
        hb = self.headings
        jb = np.clip(np.searchsorted(hb, beta) - 1, 0, hb.size - 2)
        fb = ((beta - hb[jb]) / (hb[jb + 1] - hb[jb]))[:, None]
        out = np.zeros((w.size, 6), dtype=complex)
        inside = (w >= self.omegas[0]) & (w <= self.omegas[-1])
        wt = self.omegas
        jw = np.clip(np.searchsorted(wt, w) - 1, 0, wt.size - 2)
        fw = ((w - wt[jw]) / (wt[jw + 1] - wt[jw]))[:, None]
        val = ((1.0 - fb) * ((1.0 - fw) * table[jb, jw] + fw * table[jb, jw + 1])
               + fb * ((1.0 - fw) * table[jb + 1, jw] + fw * table[jb + 1, jw + 1]))
        out[inside] = val[inside]
        out[mirror] *= MIRROR
        return out

    def excitation(self, omega, heading):
        """
        Return the Froude-Krylov plus diffraction excitation per unit wave amplitude.

        Bilinear in frequency and heading; headings beyond 180 deg by port-starboard
        symmetry. Outside the table's frequency band (below 0.05 or above 2.0 rad/s, i.e. in
        the bag's sea only the short waves beyond 2.9 wp, 2.6 % of the wave variance, whose
        loads cancel over the hull) the excitation is zero.

        Parameters
        ----------
        omega : array_like, shape (n,)
            Wave frequencies [rad/s] (absolute, positive).
        heading : float or array_like, shape (n,)
            Wave direction of travel relative to the ship [rad], 0 = following.

        Returns
        -------
        ndarray, shape (n, 6)
            Complex coefficients [N/m, N m/m] multiplying ``exp(i theta)`` at the CG.

        """
        return self._interp(self.excitation_table, omega, heading)

    def froude_krylov(self, omega, heading):
        """
        Return the Froude-Krylov part of :meth:`excitation` (same arguments and units).

        Parameters
        ----------
        omega : array_like, shape (n,)
            Wave frequencies [rad/s].
        heading : float or array_like, shape (n,)
            Relative wave heading [rad].

        Returns
        -------
        ndarray, shape (n, 6)
            Complex coefficients [N/m, N m/m].

        """
        return self._interp(self.froude_krylov_table, omega, heading)


_TABLE = {}


def table():
    """Return the committed 5415M table, read once and cached."""
    if 'default' not in _TABLE:
        _TABLE['default'] = BemTable()
    return _TABLE['default']


def main(argv=None):
    """Command-line entry point of ``make hydro``: rewrite the committed tables."""
    parser = argparse.ArgumentParser(description='Recompute the BEM tables with capytaine.')
    parser.add_argument('--out', default=str(DATA_DIR), help='output directory')
    parser.add_argument('--only', choices=('5415m', 'hemisphere'), action='append')
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    todo = args.only or ['hemisphere', '5415m']
    for name in todo:
        start = time.perf_counter()
        if name == 'hemisphere':
            data, path = compute_hemisphere_table(), out / HEMISPHERE_PATH.name
        else:
            data, path = compute_5415m_table(), out / TABLE_PATH.name
        path.write_text(json.dumps(data, separators=(',', ':')) + '\n')
        print('%s: %s, %.0f kB, %.0f s'
              % (name, path, path.stat().st_size / 1e3, time.perf_counter() - start))
    return 0


if __name__ == '__main__':
    sys.exit(main())
