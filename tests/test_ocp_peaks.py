"""The study's landing-peak rule (skiacl.ocp.analysis.landing_peaks), which the solver's analysis,
the figures and the animations all use, on hand-made force histories."""
from __future__ import annotations

import numpy as np
import pytest

from skiacl.figures.reference import landing_peaks as figure_peaks
from skiacl.ocp.analysis import landing_peaks

MID = np.arange(10) * 0.01 + 0.005  # interval midpoints, s
ACL = np.vstack([[5000, 10, 20, 30, 900, 40, 50, 60, 70, 80],   # a flight transient, then the landing peak
                 [10, 20, 30, 40, 50, 60, 70, 80, 90, 3000.0]])  # the last interval is the peak


def test_the_peak_is_taken_from_igc_on():
    peak, imax = landing_peaks(MID, ACL, 0.02)
    assert peak.tolist() == [900.0, 3000.0] and imax.tolist() == [4, 9]
    # an IGC exactly on a midpoint includes that interval
    assert landing_peaks(MID, ACL, 0.045)[1].tolist() == [4, 9]
    assert landing_peaks(MID, ACL, 0.0451)[1].tolist() == [9, 9]


def test_without_igc_or_after_the_horizon_every_interval_counts():
    for igc in (np.nan, 1.0):
        peak, imax = landing_peaks(MID, ACL, igc)
        assert peak.tolist() == [5000.0, 3000.0] and imax.tolist() == [0, 9]


def test_a_nan_in_the_window_is_a_nan_peak_and_one_before_igc_is_not():
    acl = ACL.copy()
    acl[0, 6] = np.nan
    acl[1, 0] = np.nan
    peak, _ = landing_peaks(MID, acl, 0.02)
    assert np.isnan(peak[0]) and peak[1] == 3000.0


def test_the_figures_label_the_same_peak_at_its_time_after_igc():
    peak, rel = figure_peaks(MID, ACL, 0.02)
    assert peak.tolist() == [900.0, 3000.0]
    assert rel == pytest.approx([0.045 - 0.02, 0.095 - 0.02])
    # without IGC the figures label absolute time
    assert figure_peaks(MID, ACL, np.nan)[1] == pytest.approx([0.005, 0.095])
