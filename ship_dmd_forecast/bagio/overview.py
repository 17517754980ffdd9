# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Overview figures of the committed bags (time histories, trajectory, encounter spectra).

Usage: ``python -m ship_dmd_forecast.bagio.overview --bags bags --out docs/data``. The
figures are drawn from the bags themselves (read with :func:`~.reader.read_bag`), so they
show exactly what the node and the study consume. matplotlib is imported only here and only
when a figure is drawn (the optional ``report`` extra).
"""
import argparse
from pathlib import Path
import sys

import numpy as np
from scipy.signal import welch
from ship_dmd_forecast.bagio.reader import read_bag
from ship_dmd_forecast.messages import quaternion_to_euler

#: Bags drawn per case, and the bag whose spectra are overlaid (noisy variant), if any.
CASES = {
    '5415m': ('5415m_course_keeping', '5415m_course_keeping_noisy'),
    'kcs': ('kcs_turning_circle', None),
}

#: Encounter waves shown in the time histories, and where the window starts (fraction of
#: the run: past the start-up transient and, for KCS, inside the steady turn).
WAVES_SHOWN = 6
WINDOW_START_FRACTION = 0.4

_DEG = 180.0 / np.pi


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def variables(data):
    """
    Return the plotted time histories of a bag.

    Parameters
    ----------
    data : BagData
        A bag read by :func:`~ship_dmd_forecast.bagio.reader.read_bag`.

    Returns
    -------
    list of tuple
        ``(label, time [s], values)`` with angles in degrees and rates in deg/s.

    """
    odometry = data['odometry']
    t = odometry.stamps_ns * 1e-9
    euler = quaternion_to_euler(odometry.values[:, 3:7])
    euler[:, 2] = np.unwrap(euler[:, 2])
    out = [('x [m]', t, odometry.column('x')), ('y [m]', t, odometry.column('y')),
           ('z (heave) [m]', t, odometry.column('z')),
           ('roll [deg]', t, euler[:, 0] * _DEG), ('pitch [deg]', t, euler[:, 1] * _DEG),
           ('yaw [deg]', t, euler[:, 2] * _DEG),
           ('u [m/s]', t, odometry.column('u')), ('v [m/s]', t, odometry.column('v')),
           ('w [m/s]', t, odometry.column('w')),
           ('p [deg/s]', t, odometry.column('p') * _DEG),
           ('q [deg/s]', t, odometry.column('q') * _DEG),
           ('r [deg/s]', t, odometry.column('r') * _DEG)]
    rudder = data['rudder']
    out.append(('rudder [deg]', rudder.stamps_ns * 1e-9, rudder.values[:, 0] * _DEG))
    if 'propeller' in data:
        propeller = data['propeller']
        tp = propeller.stamps_ns * 1e-9
        out += [('thrust [N]', tp, propeller.column('thrust')),
                ('torque [N m]', tp, propeller.column('torque'))]
    return out


def encounter_period(data):
    """Return the run's mean encounter period [s] from the bag metadata."""
    return float(data.metadata['run']['mean_encounter_period_s'])


def plot_time_histories(data, path):
    """
    Draw every variable over :data:`WAVES_SHOWN` encounter waves into ``path`` (PNG).

    Parameters
    ----------
    data : BagData
        The bag.
    path : Path
        Output file.

    """
    plt = _pyplot()
    period = encounter_period(data)
    histories = variables(data)
    start = max(WINDOW_START_FRACTION * histories[0][1][-1], 0.0)
    stop = start + WAVES_SHOWN * period
    columns = 3
    rows = -(-len(histories) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(13, 2.0 * rows), sharex=True,
                             squeeze=False)
    for ax, (label, t, values) in zip(axes.flat, histories):
        keep = (t >= start) & (t <= stop)
        ax.plot(t[keep], values[keep], lw=0.9)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(histories):]:
        ax.axis('off')
    for ax in axes[-1]:
        ax.set_xlabel('simulated time [s]')
    fig.suptitle(f"{data.metadata['bag']}: {WAVES_SHOWN} encounter waves "
                 f'(mean encounter period {period:.2f} s)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_spectra(data, path, noisy=None):
    """
    Draw Welch encounter spectra of the motions and rudder into ``path`` (PNG).

    Parameters
    ----------
    data : BagData
        The bag.
    path : Path
        Output file.
    noisy : BagData, optional
        A noisy variant of the same run, overlaid.

    """
    plt = _pyplot()
    period = encounter_period(data)
    # a held rudder (KCS turning circle) has no spectrum worth drawing: show thrust instead
    names = ('z (heave) [m]', 'roll [deg]', 'pitch [deg]', 'r [deg/s]', 'v [m/s]',
             'thrust [N]' if 'propeller' in data else 'rudder [deg]')
    runs = [('clean', data)] + ([('with sensor noise', noisy)] if noisy is not None else [])
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), squeeze=False)
    for label, run in runs[::-1]:
        series = {name: (t, values) for name, t, values in variables(run)}
        for ax, name in zip(axes.flat, names):
            t, values = series[name]
            rate = 1.0 / np.mean(np.diff(t))
            segment = min(values.size, int(round(40 * period * rate)))
            frequency, density = welch(values, fs=rate, nperseg=segment, detrend='linear')
            omega = 2 * np.pi * frequency
            keep = (omega > 0) & (omega < 4 * 2 * np.pi / period)
            ax.semilogy(omega[keep], density[keep] / (2 * np.pi), lw=0.9, label=label)
    for ax, name in zip(axes.flat, names):
        ax.axvline(2 * np.pi / period, color='k', lw=0.6, ls='--')
        ax.set_title(name, fontsize=10)
        ax.set_xlabel('encounter frequency [rad/s]')
        unit = name[name.index('[') + 1:-1]
        ax.set_ylabel(f'PSD [{unit}^2 s/rad]')
        ax.grid(alpha=0.3)
    if noisy is not None:
        axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{data.metadata['bag']}: Welch spectra (dashed: 2 pi / mean encounter "
                 'period)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_trajectory(data, path):
    """
    Draw the horizontal trajectory of the reference point into ``path`` (PNG).

    Parameters
    ----------
    data : BagData
        The bag.
    path : Path
        Output file.

    """
    plt = _pyplot()
    odometry = data['odometry']
    x, y = odometry.column('x'), odometry.column('y')
    fig, (ax, ax_u) = plt.subplots(1, 2, figsize=(13, 6.5),
                                   gridspec_kw={'width_ratios': (1, 1.3)})
    t = odometry.stamps_ns * 1e-9
    ax_u.plot(t, odometry.column('u'), lw=0.6, label='u [m/s]')
    ax_u.plot(t, odometry.column('r') * _DEG, lw=0.6, label='r [deg/s]')
    rudder = data['rudder']
    ax_u.plot(rudder.stamps_ns * 1e-9, rudder.values[:, 0] * _DEG, lw=0.9,
              label='rudder [deg]')
    ax_u.set_xlabel('simulated time [s]')
    ax_u.set_ylabel('u [m/s], r [deg/s], rudder [deg]')
    ax_u.grid(alpha=0.3)
    ax_u.legend()
    ax_u.set_title('surge speed, yaw rate and rudder over the run')
    ax.plot(y, x, lw=0.8)
    ax.plot(y[0], x[0], 'o', label='start')
    ax.plot(y[-1], x[-1], 's', label='end')
    ax.invert_xaxis()  # y points left (REP 103): draw it to the left
    ax.set_xlabel(f'y [m] ({odometry.frame_id}, positive left)')
    ax.set_ylabel(f'x [m] ({odometry.frame_id})')
    ax.set_aspect('equal')
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(f"{data.metadata['bag']}: trajectory "
                 f'({odometry.stamps_ns[-1] * 1e-9:.0f} s)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def make_figures(bags, out):
    """
    Draw the figures of every case whose bag exists.

    Parameters
    ----------
    bags : str or Path
        Directory holding the bags.
    out : str or Path
        Output directory of the PNG files.

    Returns
    -------
    list of Path
        Files written.

    """
    bags, out = Path(bags), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for case, (name, noisy_name) in CASES.items():
        if not (bags / name).is_dir():
            continue
        data = read_bag(bags / name)
        noisy = read_bag(bags / noisy_name) if noisy_name and (bags / noisy_name).is_dir() \
            else None
        plot_time_histories(data, out / f'{name}_time_histories.png')
        plot_spectra(data, out / f'{name}_spectra.png', noisy)
        written += [out / f'{name}_time_histories.png', out / f'{name}_spectra.png']
        if case == 'kcs':
            plot_trajectory(data, out / f'{name}_trajectory.png')
            written.append(out / f'{name}_trajectory.png')
    return written


def plot_strip_vs_bem(path, heading_deg=300.0, froude=0.33):
    """
    Compare the 5415M strip-theory reference with the committed BEM table.

    Four panels over the wave frequency at the bag's heading and speed: heave added mass
    (BEM at the encounter frequency against the constant strip value), heave and pitch
    response amplitude operators, and the roll excitation moment.

    Parameters
    ----------
    path : str or Path
        Output PNG file.
    heading_deg : float, optional
        Relative wave heading [deg] (0 = following).
    froude : float, optional
        Froude number [-].

    """
    import math
    from ship_dmd_forecast.simulation import dtmb5415m
    from ship_dmd_forecast.simulation.waves import G_STANDARD, IrregularWave
    plt = _pyplot()
    u0 = froude * math.sqrt(G_STANDARD * dtmb5415m.LPP)
    mu = math.radians(heading_deg)
    w = np.linspace(0.3, 1.6, 131)
    wave = IrregularWave(np.ones_like(w), w, np.zeros_like(w), mu)
    bem_tf = dtmb5415m._transfer_functions(wave, u0)
    strip = dtmb5415m._strip_transfer_functions(wave, u0, mu)
    h = dtmb5415m._hull()
    table = dtmb5415m.bem.table()
    a_bem, _ = table.radiation(bem_tf['omega_e'])
    k = w ** 2 / G_STANDARD
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    panels = (
        ('heave added mass / displacement mass [-]', a_bem[:, 2, 2] / h['mass'],
         np.full_like(w, strip['a33'] / h['mass'])),
        ('heave RAO [m/m]', np.abs(bem_tf['heave']), np.abs(strip['heave'])),
        ('pitch RAO / wave slope [-]', np.abs(bem_tf['pitch']) / k,
         np.abs(strip['pitch']) / k),
        ('roll excitation [MN m per m]', np.abs(bem_tf['exc'][:, 3]) / 1e6,
         np.abs(strip['K']) / 1e6),
    )
    for ax, (label, bem_curve, strip_curve) in zip(axes.ravel(), panels):
        ax.plot(w, bem_curve, label='BEM (capytaine table)')
        ax.plot(w, strip_curve, '--', label='strip theory (previous model)')
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel('wave frequency [rad/s]')
    axes[0, 0].legend()
    fig.suptitle('5415M, Fr %.2f, waves %g deg (0 = following): radiation at |w_e|, '
                 'excitation at w' % (froude, heading_deg))
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None):
    """Command-line entry point: draw the overview figures."""
    parser = argparse.ArgumentParser(description='Overview figures of the committed bags.')
    parser.add_argument('--bags', default='bags', help='bag directory (default: bags)')
    parser.add_argument('--out', default='docs/data', help='output directory')
    args = parser.parse_args(argv)
    for path in make_figures(args.bags, args.out):
        print(path)
    path = Path(args.out) / '5415m_strip_vs_bem.png'
    plot_strip_vs_bem(path)
    print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
