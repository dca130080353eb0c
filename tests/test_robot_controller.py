"""Design of the Cartesian tracking controller, checked with python-control."""

import control
import numpy as np
import pytest

from tea_cosim.errors import InputError
from tea_cosim.robot.controller import TrackingGains, design_tracking_controller, tracking_loop


@pytest.fixture(scope="module")
def design():
    return design_tracking_controller()


class TestDesign:
    def test_report_keys(self, design):
        _, report = design
        for key in ("bandwidth_hz", "gain_margin_db", "phase_margin_deg", "max_pole_magnitude", "kp"):
            assert np.isfinite(report[key])

    def test_margins(self, design):
        gains, report = design
        assert report["gain_margin_db"] > 6.0
        assert report["phase_margin_deg"] > 45.0
        assert report["phase_margin_deg"] == pytest.approx(60.0, abs=0.2)  # the binding requirement
        assert report["max_pole_magnitude"] < 1.0
        assert gains.kp_translation == gains.kp_rotation == report["kp"]

    def test_bandwidth_is_a_few_hertz(self, design):
        _, report = design
        assert 1.0 < report["bandwidth_hz"] < 10.0
        assert report["crossover_hz"] < report["bandwidth_hz"]

    def test_independent_check_with_python_control(self, design):
        gains, report = design
        L = tracking_loop(gains.kp_translation)
        T = control.feedback(L, 1)
        assert np.all(np.abs(T.poles()) < 1)
        resp = control.step_response(T, T=np.arange(0, 3, 0.01))
        y = np.squeeze(resp.outputs)
        assert y[-1] == pytest.approx(1.0, abs=1e-3)  # type-1 loop: no steady-state error
        assert y.max() < 1.15  # modest overshoot, consistent with 60 deg of phase margin
        # A gain at the gain margin puts a closed-loop pole on the unit circle.
        k_crit = gains.kp_translation * 10 ** (report["gain_margin_db"] / 20)
        poles = control.feedback(tracking_loop(k_crit), 1).poles()
        assert np.max(np.abs(poles)) == pytest.approx(1.0, abs=5e-3)

    def test_slower_servo_gives_lower_gain(self, design):
        _, slow = design_tracking_controller(servo_time_constant=0.06)
        assert slow["kp"] < design[1]["kp"]
        assert slow["bandwidth_hz"] < design[1]["bandwidth_hz"]

    def test_gain_margin_can_bind(self):
        gains, report = design_tracking_controller(gain_margin_db=20.0, phase_margin_deg=30.0)
        assert report["gain_margin_db"] == pytest.approx(20.0, abs=0.1)
        assert report["phase_margin_deg"] > 30.0

    def test_bad_inputs(self):
        with pytest.raises(InputError, match="`phase_margin_deg`: must be below 90"):
            design_tracking_controller(phase_margin_deg=95.0)
        with pytest.raises(InputError, match="`servo_time_constant`: must be finite and > 0"):
            design_tracking_controller(servo_time_constant=0.0)
        with pytest.raises(InputError, match="`delay_steps`"):
            tracking_loop(1.0, delay_steps=-1)
        with pytest.raises(InputError, match="`kp_translation`"):
            TrackingGains(kp_translation=-1.0, kp_rotation=1.0)
