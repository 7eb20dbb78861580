#!/usr/bin/env python3
"""The pictures of palsim's reports, drawn with matplotlib from the JSON and CSV files the C++ writes.

One module, one style (fonts, colours, grid, dpi) for every picture; time axes are in seconds from
the first ground-truth stamp ("time [s] from the start"), as every time in the JSON is.

  trajectory JSON OUT.png   top view (x, y) of the ground truth and the aligned estimate, ATE over time
  rpe JSON OUT.png          translation [%] and rotation [deg/m] error of every pose pair as boxplots
                            per segment length (rpg_trajectory_evaluation's relative-error boxplots)
  biases JSON OUT.png       estimated vs true gyro and accelerometer biases per axis over time
  timing JSON OUT.png       histograms of the time per frame of each stage, and their statistics
  errors JSON OUT.png       velocity, gravity (roll/pitch) and scale-drift errors over time
  features JSON OUT.png     tracked features, landmarks and the negative-plane share per frame
  online JSON OUT.png       td estimate vs truth, extrinsic rotation and translation errors over time
  band-sweep CSV OUT.png    ATE (and RPE) mean +- std per band of a band sweep
  table2 CSV OUT.png        ATE and RPE per sequence, one bar per band or estimator (Table II)
  report JSON DIR KIND...   several of the JSON pictures at once: DIR/KIND.png for each KIND

JSON: `palsim eval --json` (the trajectory pictures) or the eval-vio report.json (all of them);
null is a missing value (NaN). Uses the standard library, matplotlib and numpy only (Debian's
python3-matplotlib, which brings python3-numpy). The output is deterministic: rerunning gives the
same bytes (no time stamp or version in the PNG, a fixed SVG hash salt).
"""

import csv
import json
import math
import os
import sys

try:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as e:
    sys.stderr.write(
        'palsim_plots.py: matplotlib is not available to %s (%s): install Debian\'s python3-matplotlib '
        '(tools/setup.sh installs it), or set PALSIM_PYTHON to a Python that has it\n' % (sys.executable, e))
    sys.exit(3)


class PlotError(Exception):
    """Bad input: the message names the file (and the key)."""


# ---------------------------------------------------------------------------------------------------
# The one style.

GT_COLOR = '#333333'       # ground truth: dark grey
EST_COLOR = '#e6550d'      # estimate: orange-red
AXIS_COLORS = ('#d62728', '#2ca02c', '#1f77b4')   # x, y, z
STAGE_COLORS = {'front end': '#1f77b4', 'back end': '#2ca02c', 'total': EST_COLOR}
FAILURE_COLOR = '#c800c8'  # events in the time plots: magenta
INIT_COLOR = '#009696'     # teal
THRESHOLD_COLOR = '#999999'
TIME_LABEL = 'time [s] from the start'
WIDTH_IN = 10.0
DPI = 100

matplotlib.rcParams.update({
    'font.family': 'DejaVu Sans',
    'font.size': 9,
    'axes.titlesize': 10,
    'axes.labelsize': 9,
    'axes.grid': True,
    'axes.axisbelow': True,
    'grid.color': '#dddddd',
    'grid.linewidth': 0.6,
    'axes.edgecolor': '#5a5a5a',
    'legend.fontsize': 8,
    'legend.framealpha': 0.9,
    'lines.linewidth': 1.0,
    'figure.dpi': DPI,
    'savefig.dpi': DPI,
    'figure.facecolor': 'white',
    'svg.hashsalt': 'palsim',
    'path.simplify': False,
})


def new_figure(rows, height_per_row, title, sharex=False, height_ratios=None):
    fig, axes = plt.subplots(rows, 1, figsize=(WIDTH_IN, 0.8 + rows * height_per_row), squeeze=False,
                             sharex=sharex, gridspec_kw={'height_ratios': height_ratios} if height_ratios else None)
    fig.suptitle(title, x=0.01, ha='left', fontsize=11)
    return fig, [a[0] for a in axes]


def save(fig, out):
    """Writes out atomically (out.tmp, then renamed), without the metadata that would change per run."""
    tmp = out + '.tmp'
    try:
        fig.tight_layout()
        fig.savefig(tmp, format='png', metadata={'Software': None})
        os.replace(tmp, out)
    except OSError as e:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise PlotError('%s: cannot write the picture (%s)' % (out, e.strerror or e))
    finally:
        plt.close(fig)


# ---------------------------------------------------------------------------------------------------
# Reading.

def load_json(path):
    try:
        with open(path, encoding='utf-8') as f:
            return json.load(f)
    except OSError as e:
        raise PlotError('%s: cannot read the file (%s)' % (path, e.strerror or e))
    except ValueError as e:
        raise PlotError('%s: not valid JSON: %s' % (path, e))


class Doc:
    """A JSON document with located errors: get('a', 'b') is doc['a']['b'] or PlotError naming both."""

    def __init__(self, path, data):
        self.path, self.data = path, data

    def get(self, *keys, default=KeyError):
        node = self.data
        for k in keys:
            if isinstance(node, dict) and k in node:
                node = node[k]
            elif default is not KeyError:
                return default
            else:
                raise PlotError("%s: key '%s' is missing (is this palsim's report JSON?)" %
                                (self.path, '.'.join(keys)))
        return node

    def array(self, *keys, default=KeyError):
        """The list at keys as a float array, null as NaN (a list of triples gives an n x 3 array)."""
        values = self.get(*keys, default=default)
        try:
            a = np.array([[math.nan if v is None else v for v in x] if isinstance(x, list)
                          else (math.nan if x is None else x) for x in values], dtype=float)
        except (TypeError, ValueError):
            raise PlotError("%s: key '%s': expected a list of numbers" % (self.path, '.'.join(keys)))
        return a

    def trajectory(self):
        """The trajectory object: the top level of `palsim eval --json`, else report.json's 'trajectory'."""
        if 'matched_poses' in self.data:
            return Doc(self.path, self.data)
        t = Doc(self.path, self.get('trajectory'))
        if not t.get('available'):
            raise PlotError('%s: no trajectory to draw (%s)' % (self.path, t.get('note', default='not available')))
        return t


def finite(values):
    return values[np.isfinite(values)]


# ---------------------------------------------------------------------------------------------------
# Pieces shared by the time plots.

def events_of(doc):
    """Failure and (re-)initialization instants [s from the start]."""
    frames = doc.get('frames', default={})
    if frames.get('available'):
        return frames.get('failures_t_s', []), frames.get('initializations_t_s', [])
    inits = doc.get('initialization', 'inits', default=[])
    return [], [i['t_init_s'] for i in inits if i.get('t_init_s') is not None]


def time_axes(ax, doc, ylabel, events, from_zero=False):
    """Events as vertical lines, the x range over the whole ground truth, labels and legend."""
    failures, inits = events
    for k, t in enumerate(failures):
        ax.axvline(t, color=FAILURE_COLOR, lw=0.8, label='failure' if k == 0 else None)
    for k, t in enumerate(inits):
        ax.axvline(t, color=INIT_COLOR, lw=0.8, label='initialized' if k == 0 else None)
    t_end = doc.get('ground_truth', 't_end_s', default=None)
    ax.set_xlim(0, t_end if t_end and t_end > 0 else None)
    if from_zero:
        ax.set_ylim(bottom=0)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(ylabel)
    handles, labels = ax.get_legend_handles_labels()
    if labels:  # above the panel, where it hides no data
        ax.legend(loc='lower left', bbox_to_anchor=(0, 1.0), ncol=min(len(labels), 4), frameon=False,
                  borderaxespad=0.2)


def breaks_at_gaps(t, *columns):
    """NaN rows inserted where the step in t is more than 5 times the median step (a failure, a reset):
    the curves break there instead of drawing a chord."""
    if len(t) < 3:
        return (t,) + columns
    steps = np.diff(t)
    gaps = np.nonzero(steps > 5 * np.median(steps))[0] + 1
    out = [np.insert(t, gaps, math.nan)]
    for c in columns:
        out.append(np.insert(c, gaps, math.nan, axis=0))
    return tuple(out)


def trajectory_title(doc, traj):
    est = traj.get('est_file', default=None) or doc.get('est_file', default='estimate')
    gt = doc.get('gt_file', default=None) or doc.get('ground_truth', 'poses_file', default='ground truth')
    return '%s vs %s' % (os.path.basename(est), os.path.basename(gt))


def fmt(v, spec='%.4g'):
    return 'nan' if v is None or (isinstance(v, float) and math.isnan(v)) else spec % v


# ---------------------------------------------------------------------------------------------------
# The pictures.

def plot_trajectory(doc, out):
    traj = doc.trajectory()
    t = traj.array('per_pose', 't_s')
    gt = traj.array('per_pose', 'gt_p_m')
    est = traj.array('per_pose', 'est_aligned_p_m')
    err = traj.array('per_pose', 'ate_err_m')
    if len(t) == 0:
        raise PlotError('%s: per_pose has no pose' % doc.path)
    t, gt, est, err = breaks_at_gaps(t, gt, est, err)
    align = traj.get('alignment')
    fig, (top, bottom) = new_figure(2, 4.2, trajectory_title(doc, traj), height_ratios=[2.3, 1])
    top.set_title('alignment %s, %d matched poses, ATE rmse %s m, RPEt %s %%, RPEr %s deg/m' %
                  (align, traj.get('matched_poses'), fmt(traj.get('ate_m', 'rmse')), fmt(traj.get('rpe_t_pct'), '%.3g'),
                   fmt(traj.get('rpe_r_deg_per_m'), '%.3g')), loc='left', fontsize=9, color='#5a5a5a')
    top.plot(gt[:, 0], gt[:, 1], color=GT_COLOR, lw=2.0, label='ground truth')
    top.plot(est[:, 0], est[:, 1], color=EST_COLOR, lw=1.0, label='estimate (%s aligned)' % align)
    first = np.nonzero(np.isfinite(t))[0][0]
    top.plot(gt[first, 0], gt[first, 1], 'o', mfc='none', color=GT_COLOR, ms=7, label='start')
    top.plot(est[first, 0], est[first, 1], 'o', mfc='none', color=EST_COLOR, ms=7)
    top.set_aspect('equal', adjustable='datalim')
    top.set_xlabel('x [m] (ground-truth world)')
    top.set_ylabel('y [m]')
    top.legend(loc='upper left')
    bottom.plot(t, err, color=EST_COLOR, label='ATE error')
    rmse = traj.get('ate_m', 'rmse')
    if rmse is not None:
        bottom.axhline(rmse, color=GT_COLOR, ls='--', lw=1.0, label='rmse %s m' % fmt(rmse))
    bottom.set_xlim(min(0.0, np.nanmin(t)), None)
    bottom.set_ylim(bottom=0)
    bottom.set_xlabel(TIME_LABEL)
    bottom.set_ylabel('ATE error [m]')
    bottom.legend(loc='upper left')
    save(fig, out)


def plot_rpe(doc, out):
    traj = doc.trajectory()
    rows = traj.get('rpe')
    labels, trans, rot = [], [], []
    for r in rows:
        row = Doc(doc.path, r)
        labels.append('%.2f\n(%.0f %%)' % (row.get('length_m'), 100 * row.get('fraction')))
        trans.append(finite(row.array('pairs_trans_pct')))
        rot.append(finite(row.array('pairs_rot_deg_per_m')))
    fig, (left, right) = plt.subplots(1, 2, figsize=(WIDTH_IN, 4.6))
    fig.suptitle('relative error of every pose pair per distance travelled: ' + trajectory_title(doc, traj),
                 x=0.01, ha='left', fontsize=11)
    for ax, data, ylabel, pooled in ((left, trans, 'translation error [%]', traj.get('rpe_t_pct')),
                                     (right, rot, 'rotation error [deg/m]', traj.get('rpe_r_deg_per_m'))):
        positions = list(range(len(data)))
        filled = [k for k in positions if len(data[k]) > 0]
        # rpg_trajectory_evaluation's boxplots: box = quartiles, line = median, whiskers 1.5 IQR,
        # outliers not drawn.
        if filled:
            bp = ax.boxplot([data[k] for k in filled], positions=filled, widths=0.5, notch=False, sym='',
                            whis=1.5, patch_artist=False)
            for part in ('boxes', 'whiskers', 'caps', 'medians'):
                plt.setp(bp[part], color=EST_COLOR, lw=1.0)
        for k in positions:
            if len(data[k]) == 0:
                ax.text(k, 0, 'no pair', ha='center', va='bottom', fontsize=8, color='#5a5a5a')
        if pooled is not None:
            ax.axhline(pooled, color=GT_COLOR, ls='--', lw=1.0, label='mean of all pairs %s' % fmt(pooled, '%.3g'))
            ax.legend(loc='upper right')
        ax.set_xticks(positions)
        ax.set_xticklabels(labels, rotation=45, ha='right')
        ax.set_xlim(-0.6, len(positions) - 0.4)
        ax.set_ylim(bottom=0)
        ax.set_xlabel('distance travelled [m] (of the ground-truth path)')
        ax.set_ylabel(ylabel)
    save(fig, out)


def plot_biases(doc, out):
    t = doc.array('series', 'frames', 't_s')
    events = events_of(doc)
    fig, axes = new_figure(2, 3.0, 'estimated (thin) vs true (wide, light) IMU biases per axis')
    for ax, key, ylabel in ((axes[0], 'b_g', 'gyro bias [rad/s]'), (axes[1], 'b_a', 'accelerometer bias [m/s²]')):
        unit = '_radps' if key == 'b_g' else '_mps2'
        est = doc.array('series', 'frames', key + unit).reshape(-1, 3)
        true = doc.array('series', 'frames', key + '_true' + unit).reshape(-1, 3)
        for a, name in enumerate('xyz'):
            ax.plot(t, true[:, a], color=AXIS_COLORS[a], lw=4.0, alpha=0.35, label='true ' + name)
        for a, name in enumerate('xyz'):
            ax.plot(t, est[:, a], color=AXIS_COLORS[a], lw=1.0, label='estimate ' + name)
        time_axes(ax, doc, ylabel, events)
    save(fig, out)


def plot_errors(doc, out):
    events = events_of(doc)
    fig, axes = new_figure(3, 2.6, 'velocity, gravity (roll/pitch) and scale errors over time')
    align = doc.get('options', 'alignment', default='posyaw')
    axes[0].plot(doc.array('series', 'frames', 't_s'), doc.array('series', 'frames', 'velocity_err_mps'),
                 color=EST_COLOR, label='|v_gt - R v_est| (global %s)' % align)
    time_axes(axes[0], doc, 'velocity error [m/s]', events, from_zero=True)
    axes[1].plot(doc.array('series', 'poses', 't_s'), doc.array('series', 'poses', 'gravity_err_deg'),
                 color=EST_COLOR, label='angle between R_est^T z and R_gt^T z')
    time_axes(axes[1], doc, 'gravity error [deg]', events, from_zero=True)
    axes[2].axhline(0, color=THRESHOLD_COLOR, lw=0.8)
    axes[2].plot(doc.array('series', 'scale_drift', 't_end_s'), doc.array('series', 'scale_drift', 'scale_err_pct'),
                 color=EST_COLOR,
                 label='sim3 scale - 1 over the last %s s' % fmt(doc.get('options', 'scale_window_s', default=None), '%g'))
    time_axes(axes[2], doc, 'scale drift [%]', events)
    save(fig, out)


def plot_features(doc, out):
    events = events_of(doc)
    t = doc.array('series', 'frames', 't_s')
    features = doc.array('series', 'frames', 'features')
    neg = doc.array('series', 'frames', 'features_neg')
    fig, axes = new_figure(2, 2.8, 'features and landmarks per frame')
    axes[0].plot(t, features, color=EST_COLOR, label='tracked features')
    axes[0].plot(t, doc.array('series', 'frames', 'landmarks'), color=AXIS_COLORS[2], label='landmarks with depth')
    time_axes(axes[0], doc, 'count', events, from_zero=True)
    with np.errstate(invalid='ignore', divide='ignore'):
        share = np.where(features > 0, 100.0 * neg / features, math.nan)
    axes[1].plot(t, share, color=EST_COLOR, label='features on the negative plane (z < 0)')
    time_axes(axes[1], doc, 'negative-plane share [%]', events, from_zero=True)
    axes[1].set_ylim(0, max(10.0, 1.1 * np.nanmax(share)) if np.isfinite(share).any() else 10.0)
    save(fig, out)


def plot_online(doc, out):
    events = events_of(doc)
    t = doc.array('series', 'frames', 't_s')
    ex = bool(doc.get('online_calibration', 'ex_rotation', 'available', default=False))
    fig, axes = new_figure(3 if ex else 1, 2.6,
                           'online calibration: td, and the errors of the extrinsic T_body_cam' if ex else
                           'online calibration: td (the extrinsic\'s errors are not available, see the table)')
    td_true = doc.get('ground_truth', 'td_s', default=None)
    if td_true is not None:
        axes[0].axhline(td_true * 1e3, color=AXIS_COLORS[2], lw=4.0, alpha=0.35, label='true td')
    axes[0].plot(t, doc.array('series', 'frames', 'td_s') * 1e3, color=EST_COLOR, label='td estimate')
    time_axes(axes[0], doc, 'td [ms]', events)
    if ex:
        for ax, key, option, unit, label, ylabel in (
                (axes[1], 'ex_rot_err_deg', 'ex_rot_converged_deg', 'deg', 'angle of q_true^-1 q_est',
                 'rotation error [deg]'),
                (axes[2], 'ex_trans_err_mm', 'ex_trans_converged_mm', 'mm', '|p_est - p_true|',
                 'translation error [mm]')):
            threshold = doc.get('options', option, default=None)
            if threshold is not None:
                ax.axhline(threshold, color=THRESHOLD_COLOR, lw=2.0,
                           label='%g %s (converged below)' % (threshold, unit))
            ax.plot(t, doc.array('series', 'frames', key), color=EST_COLOR, label=label)
            time_axes(ax, doc, ylabel, events, from_zero=True)
    save(fig, out)


def plot_timing(doc, out):
    stages = (('front end', 'ms_frontend'), ('back end', 'ms_backend'), ('total', 'ms_total'))
    times = {name: finite(doc.array('series', 'frames', key)) for name, key in stages}
    stats = {name: doc.get('frames', key, default={}) for name, key in stages}
    fig, (hist, bars) = plt.subplots(1, 2, figsize=(WIDTH_IN, 4.8), gridspec_kw={'width_ratios': [2.2, 1]})
    fig.suptitle('time per frame of each stage', x=0.01, ha='left', fontsize=11)
    total = times['total']
    if len(total) == 0:
        hist.text(0.5, 0.5, 'no frame has a total time', ha='center', va='center', transform=hist.transAxes)
    else:
        # Bins as the table's histogram: timing_bin_ms, else 40 up to the 99.5th percentile; the last
        # bin holds everything above.
        hi = float(np.sort(total)[min(len(total) - 1, max(0, math.ceil(0.995 * len(total)) - 1))])
        bin_ms = doc.get('options', 'timing_bin_ms', default=0) or max(hi, 1e-3) / 40.0
        n_bins = max(1, math.ceil(max(hi, bin_ms) / bin_ms))
        edges = np.arange(n_bins + 2) * bin_ms
        for name, _ in stages:
            v = times[name]
            if len(v):
                hist.hist(np.minimum(v, edges[-1] - 0.5 * bin_ms), bins=edges, histtype='step',
                          color=STAGE_COLORS[name], lw=1.5 if name == 'total' else 1.0, label=name)
        for value, ls, what in ((stats['total'].get('mean'), '-', 'mean'), (stats['total'].get('p99'), '--', 'p99')):
            if value is not None:
                hist.axvline(value, color=GT_COLOR, ls=ls, lw=1.0, label='total %s %s ms' % (what, fmt(value, '%.3g')))
        hist.set_xlim(0, edges[-1])
        hist.legend(loc='upper right')
    hist.set_xlabel('time per frame [ms] (last bin: everything above)')
    hist.set_ylabel('frames')
    # The stage breakdown: mean, median and p99 of each stage.
    width = 0.25
    for k, (what, shade) in enumerate((('mean', 1.0), ('median', 0.65), ('p99', 0.35))):
        values = [stats[name].get(what) for name, _ in stages]
        values = [math.nan if v is None else v for v in values]
        bars.bar(np.arange(len(stages)) + (k - 1) * width, values, width, color=GT_COLOR, alpha=shade, label=what)
    bars.set_xticks(range(len(stages)))
    bars.set_xticklabels(['%s\n(%d frames)' % (name, stats[name].get('count', 0)) for name, _ in stages])
    bars.set_ylabel('time per frame [ms]')
    bars.legend(loc='upper left')
    save(fig, out)


BAND_COLUMNS = ('band', 'min_deg', 'max_deg', 'runs', 'ok', 'failed', 'ate_mean_m', 'ate_std_m', 'rpet_mean_pct',
                'rpet_std_pct', 'rper_mean_deg_per_m', 'rper_std_deg_per_m')


def read_band_csv(path):
    try:
        with open(path, newline='', encoding='utf-8') as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise PlotError('%s: cannot read the file (%s)' % (path, e.strerror or e))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise PlotError('%s: empty, expected the header %s' % (path, ','.join(BAND_COLUMNS)))
    header = [c.strip().lstrip('#') for c in rows[0]]
    missing = [c for c in BAND_COLUMNS if c not in header]
    if missing:
        raise PlotError('%s: line 1: missing column(s) %s' % (path, ', '.join(missing)))
    out = []
    for line, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise PlotError('%s: line %d: expected %d columns, got %d' % (path, line, len(header), len(r)))
        row = {}
        for name in BAND_COLUMNS:
            text = r[header.index(name)].strip()
            if name == 'band':
                row[name] = text
                continue
            try:
                row[name] = float(text) if text.lower() not in ('', 'nan', 'null') else math.nan
            except ValueError:
                raise PlotError("%s: line %d: column '%s': expected a number, got '%s'" % (path, line, name, text))
        out.append(row)
    if not out:
        raise PlotError('%s: no band rows' % path)
    return out


def plot_band_sweep(path, out):
    rows = read_band_csv(path)
    labels = [r['band'] if math.isnan(r['min_deg']) else '%g–%g' % (r['min_deg'], r['max_deg']) for r in rows]
    x = np.arange(len(rows))
    fig, axes = plt.subplots(1, 3, figsize=(WIDTH_IN + 2, 4.2))
    fig.suptitle('band sweep: mean ± std over the runs with a trajectory, per band; ok = runs without a failure (%s)'
                 % os.path.basename(path),
                 x=0.01, ha='left', fontsize=11)
    for ax, key, ylabel in ((axes[0], 'ate', 'ATE [m]'), (axes[1], 'rpet', 'RPEt [%]'),
                            (axes[2], 'rper', 'RPEr [deg/m]')):
        unit = {'ate': '_m', 'rpet': '_pct', 'rper': '_deg_per_m'}[key]
        mean = np.array([r[key + '_mean' + unit] for r in rows])
        std = np.array([r[key + '_std' + unit] for r in rows])
        ax.errorbar(x, mean, yerr=np.where(np.isfinite(std), std, 0), fmt='o-', color=EST_COLOR, ecolor=GT_COLOR,
                    capsize=4, lw=1.0)
        top = np.nanmax(mean + np.nan_to_num(std)) if np.isfinite(mean).any() else 1.0
        for k, r in enumerate(rows):
            ax.annotate('%d/%d ok' % (r['ok'], r['runs']), (k, 0), xytext=(0, 3), textcoords='offset points',
                        ha='center', va='bottom', rotation=90, fontsize=7,
                        color=FAILURE_COLOR if r['failed'] > 0 else '#5a5a5a')
        ax.set_ylim(0, 1.15 * top if top > 0 else 1.0)
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=45, ha='right')
        ax.set_xlim(-0.5, len(rows) - 0.5)
        ax.set_xlabel('band [deg] (angle from the optical axis)')
        ax.set_ylabel(ylabel)
    save(fig, out)


TABLE2_METRICS = (('ate_m', 'ATE [m]'), ('rpet_pct', 'RPEt [%]'), ('rper_deg_per_m', 'RPEr [deg/m]'))
TABLE2_COLORS = (EST_COLOR, '#3182bd', '#31a354', '#756bb1', '#636363', '#e7ba52')


def read_table2_csv(path):
    """Table II's table.csv: a sequence column, then NAME_ate_m, NAME_rpet_pct, NAME_rper_deg_per_m and
    NAME_failures for each band or estimator NAME; the row 'mean' is the average."""
    try:
        with open(path, newline='', encoding='utf-8') as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except OSError as e:
        raise PlotError('%s: cannot read the file (%s)' % (path, e.strerror or e))
    if not rows:
        raise PlotError('%s: empty, expected the header sequence,NAME_ate_m,...' % path)
    header = [c.strip().lstrip('#') for c in rows[0]]
    if header[0] != 'sequence':
        raise PlotError("%s: line 1: expected the first column 'sequence', got '%s'" % (path, header[0]))
    names = [c[:-len('_ate_m')] for c in header if c.endswith('_ate_m')]
    if not names:
        raise PlotError('%s: line 1: no NAME_ate_m column' % path)
    for n in names:
        for key, _ in TABLE2_METRICS:
            if n + '_' + key not in header:
                raise PlotError('%s: line 1: missing column %s_%s' % (path, n, key))
    seqs, values = [], {(n, k): [] for n in names for k, _ in TABLE2_METRICS}
    for line, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise PlotError('%s: line %d: expected %d columns, got %d' % (path, line, len(header), len(r)))
        seqs.append(r[0].strip())
        for n in names:
            for key, _ in TABLE2_METRICS:
                col = n + '_' + key
                text = r[header.index(col)].strip()
                try:
                    values[(n, key)].append(float(text) if text.lower() not in ('', 'nan', 'null') else math.nan)
                except ValueError:
                    raise PlotError("%s: line %d: column '%s': expected a number, got '%s'" % (path, line, col, text))
    if not seqs:
        raise PlotError('%s: no sequence rows' % path)
    return seqs, names, values


def plot_table2(path, out):
    seqs, names, values = read_table2_csv(path)
    x = np.arange(len(seqs))
    width = 0.8 / len(names)
    fig, axes = new_figure(len(TABLE2_METRICS), 2.4, 'Table II: per sequence and the mean, one bar per band or '
                           'estimator; no bar: no trajectory (%s)' % os.path.basename(path), sharex=True)
    for ax, (key, ylabel) in zip(axes, TABLE2_METRICS):
        for k, n in enumerate(names):
            v = np.array(values[(n, key)])
            ax.bar(x - 0.4 + width * (k + 0.5), np.nan_to_num(v), width, color=TABLE2_COLORS[k % len(TABLE2_COLORS)],
                   label=n if key == TABLE2_METRICS[0][0] else None)
        ax.set_ylabel(ylabel)
        ax.set_xlim(-0.5, len(seqs) - 0.5)
        if 'mean' in seqs:
            ax.axvline(seqs.index('mean') - 0.5, color=GT_COLOR, lw=0.8)
    axes[0].legend(loc='upper left', ncol=len(names), fontsize=8)
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels(seqs, rotation=30, ha='right')
    axes[-1].set_xlabel('sequence')
    save(fig, out)


JSON_PLOTS = {
    'trajectory': plot_trajectory,
    'rpe': plot_rpe,
    'biases': plot_biases,
    'timing': plot_timing,
    'errors': plot_errors,
    'features': plot_features,
    'online': plot_online,
}

USAGE = 'usage: palsim_plots.py {%s} JSON OUT.png | band-sweep CSV OUT.png | table2 CSV OUT.png | report JSON DIR KIND...' % (
    '|'.join(JSON_PLOTS))


def main(argv):
    if len(argv) < 3 or argv[0] in ('-h', '--help'):
        sys.stderr.write(USAGE + '\n' + __doc__)
        return 0 if argv[:1] in (['-h'], ['--help']) else 2
    command, args = argv[0], argv[1:]
    try:
        if command == 'band-sweep' and len(args) == 2:
            plot_band_sweep(args[0], args[1])
        elif command == 'table2' and len(args) == 2:
            plot_table2(args[0], args[1])
        elif command in JSON_PLOTS and len(args) == 2:
            JSON_PLOTS[command](Doc(args[0], load_json(args[0])), args[1])
        elif command == 'report' and len(args) >= 3:
            unknown = [k for k in args[2:] if k not in JSON_PLOTS]
            if unknown:
                raise PlotError('report: unknown picture(s) %s (known: %s)' % (', '.join(unknown), ', '.join(JSON_PLOTS)))
            doc = Doc(args[0], load_json(args[0]))
            for kind in args[2:]:
                JSON_PLOTS[kind](doc, os.path.join(args[1], kind + '.png'))
        else:
            sys.stderr.write(USAGE + '\n')
            return 2
    except PlotError as e:
        sys.stderr.write('palsim_plots.py: %s\n' % e)
        return 1
    except (KeyError, TypeError, IndexError, ValueError, AttributeError) as e:
        sys.stderr.write('palsim_plots.py: %s: unexpected content for %s (%s: %s)\n' %
                         (args[0], command, type(e).__name__, e))
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
