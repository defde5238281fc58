"""Verb ``diagnose``: where model and sensors disagree, which effect is missing,
how much better the model is with it.

    wheeltherm diagnose SESSION --car CAR.toml [--params P.toml] [--without EFFECT]...
                        --report DIR --json OUT.json [--params-out NEW.toml] [--force]

Method (what the numbers in the report mean)

1. Split.  The first ``--fit-fraction`` (60 %) of the session is fitted, the
   rest is held out; every RMSE in the JSON is on the held-out part.
2. Normalisation.  Each measured channel's residual is divided by the fit-part
   RMSE of the starting model (floored at the sensor class, see
   ``calibrate.ACCURACY``), so every channel starts at weight one and a fit
   cannot buy a better disc with a worse tyre.
3. Base calibration (``wheeltherm.calibrate``).  ``effects.calibration_knobs``:
   what a team calibrates -- disc heat capacity, pad mu and brake cooling per
   axle, the heat paths to the rim, the tyre's inner and outer heat transfer,
   the SEL scale, and the disc structure's coefficients -- each within
   physical bounds, fitted with scipy's least_squares (trf) through the
   reference build of firmware/core.  Each knob's uncertainty comes from the
   Jacobian at the solution; the report lists the knobs the session cannot
   determine.
4. Candidates.  Every effect of the catalogue that is off is switched on with
   its coefficient (``effects.EFFECT_COEFFICIENT``) and fitted together with
   every knob by a few Gauss-Newton steps from one Jacobian taken afresh at
   the calibrated values with the candidate on (``Problem.extend(fresh=True)``),
   on the fit part, from two starts (the coefficient at the parameter set's
   value, and at its lower bound: the effect barely on, where the
   calibration without it stands); the start with the lower fit-part cost is
   kept, and if its cost is still above the calibration's (which the
   candidate barely on all but contains), it takes as many steps again from a
   Jacobian taken afresh where it ended, for its rank (its proper fit goes on
   from the screen's own end).  That screen only ranks: the best ``search.FULL_FITS`` (2) by the
   fit-part cost it explains and the best 2 by held-out score are then
   fitted properly (trf from the screen's values, a fresh Jacobian each
   iteration, at most ``search.FULL_NFEV`` iterations), and steps 5-6 use
   those scores.
   Candidates run in parallel in ``--jobs`` forked worker processes (the
   fit's Python side holds the GIL), each with ``--jobs`` threads for its
   Jacobian's columns, as the base calibration's run (the core releases the
   GIL; ``wheeltherm.parallel``).  A proper fit's Jacobian at its solution is
   taken only when used (the named fit's uncertainties, a tie with a knob).
5. Score.  Per measured quantity q (pTyre, TTyreGas, TLiner, TDisc) the
   held-out normalised RMS over the corners, E_q; the score of a candidate is
   sum_q ln(E_q before / E_q after).  Each quantity counts once whatever its
   error level, and a candidate that helps one quantity by hurting another
   gains nothing.
6. Selection.  The best properly fitted candidate is named when its score
   is at least ``SCORE_THRESHOLD`` (0.3: e.g. a 26 % lower RMSE in one
   quantity, the others unchanged) and exceeds the runner-up by
   ``SCORE_MARGIN`` (0.25).  Identifiability: when another properly fitted
   candidate above the threshold is within ``SCORE_MARGIN`` or within
   ``search.NOISE_SIGMAS`` (2) of the lead's noise (the delete-one-block
   jackknife of the score difference over 8 held-out time blocks), the round
   is ambiguous: the report and the JSON (``"ambiguous"``) name the
   candidates side by side and none is switched on, unless the best also
   leads that rival on the fit part by more than 2 sigma of that part's own
   jackknife (and ``SCORE_MARGIN``): with one coefficient each, the fit-part
   errors compare two fits of equal freedom.  An effect whose term reaches
   some corners only (``search.ACTS_ON``: exhaust_heating, the rear) is
   named only if its score over those corners' quantities clears the
   threshold too; otherwise its gain is the other knobs' refit and nothing is
   named that round.  A candidate whose
   coefficient trades off with a calibrated knob (|correlation| >= 0.95)
   while its score is within 2 sigma of nothing is reported as
   indistinguishable from that knob (``"indistinguishable"``).  The
   named candidate's proper fit, with every knob's uncertainty, is the new
   calibration, and the search repeats until no candidate qualifies.  An
   ACTS_ON effect is named on its fit with every knob, as its rivals are
   fitted, but becomes the calibration fitted with its coefficient and the
   knobs of its corners' axles alone (the exhaust: the rear's disc mass, pad
   mu and cooling), every other knob held where the calibration has it, so
   the corners it does not reach keep their calibration
   (``search._adopted_fit``); the held knobs keep their uncertainty from the
   fit that made them.
7. Localisation.  Residuals (prediction minus measurement) of the calibrated
   start and of the final model by driving phase (``metrics.phases``), speed
   band, axle and corner, and per minute; tables and PNGs in the report.
   What the model cannot explain: wherever the final model's held-out RMSE
   (a quantity over all corners, its worst corner, phase, speed band) stays
   above ``localise.UNEXPLAINED_FACTOR`` (3) times the sensor's noise,
   estimated from the measurement itself, the report, the JSON
   (``"unexplained": [{"quantity", "where", "rmse", "noise"}]``) and a plot
   say so.
8. Firmware.  Unless ``--no-firmware``: the firmware is built with
   ``make BUILD=<tmp>/{before,after}``, once from the starting parameters and
   once from the new ones (nothing compiled the second time when the new
   parameters give the same table), the session's input frames
   (``replay.Source.from_session``, encoded once) are replayed through
   ``wheeltherm-ecu --stdio``, and the held-out RMSE of the decoded
   predictions (``replay.predictions``, ``metrics.compare``) is printed side
   by side.  This runs in a worker process beside steps 3-7
   (``firmware.FirmwareCheck``).  Only every 50th tick's output frames are parsed and
   decoded (twice the TPMS rate): parsing and decoding all million output
   frames of a 20-minute replay would take longer than the diagnosis.

Checks on input
    A truncated CAN log, a session without a measured channel that varies in
    both parts, a car file whose tyre radius does not match the session (wheel
    speed x radius against aLat / yawRate in corners, and a top speed no car
    reaches), a car file whose cold pressure is far from the session's first
    TPMS readings, and unknown effect names are WheelthermErrors (exit 2).  Outputs that exist are not
    overwritten without ``--force``.
"""

from __future__ import annotations

from .checks import check_car, check_effects, load_session
from .command import add_parser, cmd_diagnose
from .firmware import firmware_rmse, run_firmware
from .localise import Residuals, localise, residuals_of, worst_windows
from .search import AFFECTS, SCORE_MARGIN, SCORE_THRESHOLD, Diagnosis, Step, diagnose

__all__ = ["AFFECTS", "SCORE_MARGIN", "SCORE_THRESHOLD", "Diagnosis", "Residuals", "Step",
           "add_parser", "check_car", "check_effects", "cmd_diagnose", "diagnose", "firmware_rmse",
           "load_session", "localise", "residuals_of", "run_firmware", "worst_windows"]
