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
3. Base calibration.  ``effects.BASE_KNOBS``: pad mu and the brake convection
   scale of each axle, fitted with scipy's least_squares (trf, log-space
   bounds of x0.2..x5) through the reference build of firmware/core.  Tyre
   heat-transfer coefficients are deliberately not in the base set: on
   sessions from tools/gen_session.py they fit the first part better and the
   held-out part worse (they soak up the truth's distributed carcass and tread
   ribs), and they would absorb exactly the signatures an effect must explain.
4. Candidates.  Every effect of the catalogue that is off is switched on with
   its coefficient (``effects.EFFECT_COEFFICIENT``), and the coefficient is
   fitted together with the base knobs, on the fit part.  Candidates run in
   parallel in forked worker processes: the core is reentrant, but a fit's
   Python side (scipy's least_squares, the residuals) holds the GIL, so
   threads would take turns.
5. Score.  Per measured quantity q (pTyre, TTyreGas, TLiner, TDisc) the
   held-out normalised RMS over the corners, E_q; the score of a candidate is
   sum_q ln(E_q before / E_q after).  Each quantity counts once whatever its
   error level, and a candidate that helps one quantity by hurting another
   gains nothing.
6. Selection.  The best candidate is named when its score is at least
   ``SCORE_THRESHOLD`` (1.0: e.g. a 63 % lower RMSE in one quantity, or 28 %
   in each of three, the others unchanged) and exceeds the runner-up by
   ``SCORE_MARGIN`` (0.5).  It is enabled with its fitted coefficient, its
   coefficient joins the knobs, and the search repeats until no candidate
   qualifies.  Measured on 15-minute sessions of tools/gen_session.py: a
   missing effect scores 1.6 (road_conduction) to 5.8 (strain_energy_loss);
   what is not missing scores up to 0.6 -- exhaust_heating standing in for a
   missing tyre heat source, and sidewall_heating soaking up the truth's
   distributed carcass once the rest is right.  The threshold sits between.
   The price: exhaust_heating (0.34) and tpms_lag (0.1-0.2) hidden in those
   sessions stay below it, their signatures being smaller than what the
   truth's extra structure leaves in any calibrated reduced model.
7. Localisation.  Residuals (prediction minus measurement) of the calibrated
   start and of the final model by driving phase (``metrics.phases``), speed
   band, axle and corner, and per minute; tables and PNGs in the report.
8. Firmware.  Unless ``--no-firmware``: the firmware is built twice with
   ``make BUILD=<tmp>/{before,after}``, once from the starting parameters and
   once from the new ones, the session's input frames (``replay.Source.from_session``)
   are replayed through ``wheeltherm-ecu --stdio``, and the held-out RMSE of
   the decoded predictions (``replay.predictions``, ``metrics.compare``) is
   printed side by side.  Only every 50th tick's output frames are parsed and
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
