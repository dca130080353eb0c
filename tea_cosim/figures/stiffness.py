"""Figures of notebook 01: the arm's tracking loop and the stiffness measurement (one trace, a population, the
error against averaging time and sensor noise, and what that error does to the motion time).

Each function takes what :mod:`tea_cosim.stiffness` and :mod:`tea_cosim.robot.controller` compute and returns a
:class:`matplotlib.figure.Figure`; :func:`motion_time_error` computes the last figure's data.
"""

import numpy as np

from ..errors import InputError
from ._style import new_figure, require_keys

__all__ = ["tracking_loop_response", "measurement_traces", "measured_against_true", "averaging_error",
           "motion_time_error", "motion_time_error_figure"]


def tracking_loop_response(design):
    """Open-loop frequency response with its margins, and the closed loop's step response.

    Parameters
    ----------
    design : dict
        The report of :func:`tea_cosim.robot.controller.design_tracking_controller` (``kp``,
        ``servo_time_constant``, ``dt``, ``delay_steps``, ``phase_margin_deg``, ``gain_margin_db``,
        ``bandwidth_hz``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import control

    from ..robot.controller import tracking_loop

    require_keys(design, ("kp", "servo_time_constant", "dt", "delay_steps", "phase_margin_deg", "gain_margin_db",
                          "bandwidth_hz"), "design")
    loop = tracking_loop(design["kp"], design["servo_time_constant"], design["dt"], design["delay_steps"])
    omega = np.geomspace(0.1, np.pi / design["dt"] * 0.999, 400)
    response = control.frequency_response(loop, omega)
    step = control.step_response(control.feedback(loop, 1), T=np.arange(0, 1.0, design["dt"]))
    fig = new_figure((14, 3.6))
    axes = fig.subplots(1, 3)
    axes[0].semilogx(omega / (2 * np.pi), 20 * np.log10(np.abs(response.complex)))
    axes[0].axhline(0, c="k", lw=0.8)
    axes[0].set(xlabel="frequency [Hz]", ylabel="|L| [dB]", title=f"open loop, kp = {design['kp']:.2f} 1/s")
    axes[1].semilogx(omega / (2 * np.pi), np.degrees(np.unwrap(np.angle(response.complex))))
    axes[1].axhline(-180, c="k", lw=0.8)
    axes[1].set(xlabel="frequency [Hz]", ylabel="phase of L [deg]",
                title=f"PM {design['phase_margin_deg']:.0f}°, GM {design['gain_margin_db']:.1f} dB")
    axes[2].step(step.time, step.outputs, where="post")
    axes[2].set(xlabel="time [s]", ylabel="tracked / reference",
                title=f"closed loop, bandwidth {design['bandwidth_hz']:.2f} Hz")
    return fig


def measurement_traces(measurements, procedure):
    """Force and height over one measurement each, with the averaging windows and the samples averaged.

    Parameters
    ----------
    measurements : sequence of tea_cosim.stiffness.StiffnessMeasurement
        Measurements with their records (``measure_stiffness`` keeps them), one column each.
    procedure : tea_cosim.stiffness.StiffnessProcedure
        The procedure they used (its sample rate shades the windows).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not measurements:
        raise InputError("Parameter `measurements`: expected at least one measurement")
    fig = new_figure((5.2 * len(measurements), 6))
    axes = fig.subplots(2, len(measurements), sharex=True, squeeze=False)
    for j, m in enumerate(measurements):
        d = m.record.data
        t = d["time"]
        for ax in axes[:, j]:
            for ts in (m.sample_times_before, m.sample_times_after):
                ax.axvspan(ts[0] - 1 / procedure.sample_rate, ts[-1], color="C2", alpha=0.12)
        ax = axes[0, j]
        ax.plot(t, d["measured_Fz"], lw=0.8, label="measured Fz (arm's estimate)")
        ax.plot(t, d["Fz"], "k", lw=1, label="true Fz (plant)")
        ax.plot(m.sample_times_before, m.samples_before, "o", color="C2", ms=3, label="10 Hz samples")
        ax.plot(m.sample_times_after, m.samples_after, "o", color="C2", ms=3)
        ax.axhline(m.force_before, color="C2", ls=":")
        ax.axhline(m.force_after, color="C2", ls=":")
        ax.set(ylabel="Fz on the hand [N]",
               title=f"true k = {m.true_stiffness:.0f} N/m, measured {m.stiffness:.0f} ± {m.standard_error:.0f} N/m")
        if m.force_limited:
            ax.axvline(m.limit_time, color="C3", ls="--", lw=1, label=f"force limit at {m.limit_time:.2f} s")
        ax.legend(fontsize=7, loc="lower left")
        ax = axes[1, j]
        ax.plot(t, d["ref_z"] * 1e3, "--", label="lift reference")
        ax.plot(t, d["pose_z"] * 1e3, label="hand z (true, with deflection)")
        ax.plot(m.sample_times_before, m.heights_before * 1e3, "o", color="C2", ms=3, label="z the robot estimates")
        ax.plot(m.sample_times_after, m.heights_after * 1e3, "o", color="C2", ms=3)
        ax.set(xlabel="time [s]", ylabel="hand z [mm]")
        ax.legend(fontsize=7, loc="upper left")
    return fig


def measured_against_true(pop):
    """Measured against true stiffness over a population of branches, and the relative error.

    Parameters
    ----------
    pop : dict
        :func:`tea_cosim.stiffness.population_study`'s result: ``true_stiffness``, ``stiffness``,
        ``standard_error`` (N/m), ``relative_error`` and ``force_limited``, each of shape (n_branches,).

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_keys(pop, ("true_stiffness", "stiffness", "standard_error", "relative_error", "force_limited"), "pop")
    k_true, k_meas, se = (np.asarray(pop[c], dtype=float) for c in ("true_stiffness", "stiffness", "standard_error"))
    lim = np.asarray(pop["force_limited"], dtype=bool)
    fig = new_figure((11, 4.3))
    ax, bx = fig.subplots(1, 2)
    ax.errorbar(k_true[~lim], k_meas[~lim], yerr=se[~lim], fmt="o", ms=4, label="full 1 cm lift")
    ax.errorbar(k_true[lim], k_meas[lim], yerr=se[lim], fmt="s", ms=4, label="force-limited lift")
    line = np.array([k_true.min() * 0.8, k_true.max() * 1.2])
    ax.plot(line, line, "k--", lw=1, label="measured = true")
    ax.set(xscale="log", yscale="log", xlabel="true k (branch + petiole in series) [N/m]",
           ylabel="measured k [N/m]", title=f"{k_true.size} simulated branches")
    ax.legend(fontsize=8)
    bx.errorbar(k_true, 100 * np.asarray(pop["relative_error"]), yerr=100 * se / k_true, fmt="o", ms=4)
    bx.axhline(0, color="k", lw=1)
    bx.set(xscale="log", xlabel="true k [N/m]", ylabel="measured / true - 1 [%]", title="relative error")
    return fig


def averaging_error(by_time, by_noise):
    """RMS error of k against the averaging time (with the ``1/sqrt(T)`` law and the noiseless floor) and
    against the sensor noise.

    Parameters
    ----------
    by_time : dict
        :func:`tea_cosim.stiffness.averaging_error_study` over averaging times at one noise scale:
        ``averaging_time`` (n_t,), ``true_stiffness`` (n_k,), ``rms_error_by_branch`` (n_t, 1, n_k),
        ``force_noise`` (1,).
    by_noise : dict
        The same over noise scales at 1 s: ``noise_scale`` and ``force_noise`` (n_s,), ``rms_error_by_branch``
        (1, n_s, n_k).

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_keys(by_time, ("averaging_time", "true_stiffness", "rms_error_by_branch", "force_noise"), "by_time")
    require_keys(by_noise, ("noise_scale", "force_noise", "rms_error_by_branch"), "by_noise")
    T = np.asarray(by_time["averaging_time"], dtype=float)
    rms_t, rms_n = by_time["rms_error_by_branch"][:, 0], by_noise["rms_error_by_branch"][0]
    i_quiet, i_1s = int(np.argmin(by_noise["noise_scale"])), int(np.argmin(np.abs(T - 1.0)))
    fig = new_figure((11, 4.3))
    ax, bx = fig.subplots(1, 2)
    for m, k in enumerate(by_time["true_stiffness"]):
        line, = ax.plot(T, 100 * rms_t[:, m], "o-", label=f"k = {k:.0f} N/m")
        ax.axhline(100 * rms_n[i_quiet, m], ls=":", color=line.get_color())
        ax.plot(T, 100 * rms_t[i_1s, m] * np.sqrt(T[i_1s] / T), "-", color=line.get_color(), lw=0.6, alpha=0.6)
        bx.plot(by_noise["force_noise"], 100 * rms_n[:, m], "o-", label=f"k = {k:.0f} N/m")
    ax.axvline(1.0, color="grey", ls="--", lw=1)
    ax.plot([], [], "k:", label="no noise (at 1 s)")
    ax.set(xscale="log", yscale="log", xlabel="averaging time T per window [s]",
           ylabel="RMS relative error of k [%]", title="error against averaging time")
    ax.set_xticks(T, [f"{t:g}" for t in T])
    ax.minorticks_off()
    ax.legend(fontsize=8)
    bx.axvline(by_time["force_noise"][0], color="grey", ls="--", lw=1)
    bx.set(xlabel="force noise on each 10 Hz sample [N] (dashed: assumed)", ylabel="RMS relative error of k [%]",
           title="error against sensor noise (T = 1 s)")
    bx.legend(fontsize=8)
    return fig


def motion_time_error(law, stiffnesses, relative_errors):
    """Error of the motion time ``T(k)`` caused by a relative error of the measured stiffness.

    ``law.predict(k (1 + e)) - law.predict(k)`` for every branch ``k`` and error ``e`` of that branch.

    Parameters
    ----------
    law : tea_cosim.timing.TimingModel
        The motion-time law (the paper's eq. (10), for example).
    stiffnesses : array_like, shape (n_k,)
        Branch stiffnesses (N/m, > 0).
    relative_errors : array_like, shape (n_settings, n_k)
        Relative error of each branch's measurement in each setting (e.g. RMS errors per averaging time).

    Returns
    -------
    numpy.ndarray, shape (n_settings, n_k)
        Motion-time errors in steps.

    Examples
    --------
    >>> from tea_cosim.paper import PAPER_LAW
    >>> motion_time_error(PAPER_LAW, [100.0], [[0.0], [0.1]]).round(2).tolist()
    [[0.0], [0.31]]
    """
    k = np.asarray(stiffnesses, dtype=float)
    err = np.asarray(relative_errors, dtype=float)
    if k.ndim != 1 or not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise InputError(f"Parameter `stiffnesses`: expected finite values > 0 in one dimension, got {stiffnesses!r}")
    if err.ndim != 2 or err.shape[1] != k.size:
        raise InputError(f"Parameter `relative_errors`: expected shape (n_settings, {k.size}), got {err.shape}")
    return np.array([[law.predict(ki * (1 + e)) - law.predict(ki) for ki, e in zip(k, row)] for row in err])


def motion_time_error_figure(by_time, dT, law):
    """Motion-time error against the whole measurement's duration, one curve per branch.

    Parameters
    ----------
    by_time : dict
        :func:`tea_cosim.stiffness.averaging_error_study` over averaging times: ``averaging_time`` (n_t,),
        ``procedure_time`` (n_t,) in s and ``true_stiffness`` (n_k,).
    dT : array_like, shape (n_t, n_k)
        :func:`motion_time_error` of those branches at each averaging time (steps).
    law : tea_cosim.timing.TimingModel
        The motion-time law (for the legend's T(k)).

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_keys(by_time, ("averaging_time", "procedure_time", "true_stiffness"), "by_time")
    dT = np.asarray(dT, dtype=float)
    fig = new_figure((5.5, 3.8), layout=None)
    ax = fig.add_subplot()
    for m, k in enumerate(by_time["true_stiffness"]):
        ax.plot(by_time["procedure_time"], dT[:, m], "o-", label=f"k = {k:.0f} N/m (T = {law.predict(k):.0f} steps)")
    for a, t in enumerate(by_time["averaging_time"]):
        ax.annotate(f"{t:g} s", (by_time["procedure_time"][a], dT[a].max()), textcoords="offset points",
                    xytext=(2, 4), fontsize=7)
    ax.axhline(1.0, color="k", ls="--", lw=1, label="one 10 Hz step")
    ax.set(xlabel="whole measurement [s] (labels: averaging time)", ylabel="motion-time error [steps]",
           title="what the stiffness error does to the motion time")
    ax.legend(fontsize=8)
    return fig
