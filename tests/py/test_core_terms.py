"""The terms of issue 7 in both builds of firmware/core, on a session of the
independent truth (tools/truth): the fixed build tracks the double within
the issue's limits (0.05 degC, 0.5 mbar) on all seven outputs with every new
effect on and off, and each term moves what it should (a term switched on that
changes nothing would pass the first check)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheeltherm.core import CORNERS, Model
from wheeltherm.params import load_phys
from gen_module import gen_session as _gen

ROOT = Path(__file__).resolve().parents[2]
CAR = ROOT / "data" / "car.toml"
PARAMS = ROOT / "data" / "params.toml"
NEW = ("disc_surface", "disc_sensor", "disc_ambient_radiation", "hub_conduction",
       "duct_air_heating", "contact_patch", "pad_mu_temperature", "pad_node", "tread_ribs")
OUTPUTS = ("TLinerPred", "pTyrePred", "TGasPred", "TDiscPred", "TRimPred", "TBulkPred", "TSurfPred")
# measured 0.02 degC / 0.03 mbar over 15 minutes, the disc 0.09 degC with
# pad_mu_temperature (the face feeds back on its own heat input); limits about
# 1.5-3x that, within the 0.05 degC liner and 0.5 mbar
LIMIT = {"pTyrePred": 0.1e-3, "TDiscPred": 0.15}
LIMIT_DEFAULT = 0.03


@pytest.fixture(scope="module")
def session():
    return _gen().generate(900.0, 11, [100.0, 50.0, 0.0], [], CAR, ROOT / "data" / "truth_params.toml")[0]


@pytest.mark.parametrize("on", [True, False], ids=["new-terms-on", "new-terms-off"])
def test_fixed_tracks_double(session, on):
    phys = load_phys(CAR, PARAMS, {f"effects.{e}": on for e in NEW})
    ref, fix = Model(phys, "ref").run(session), Model(phys, "fix").run(session)
    for q in OUTPUTS:
        for c in CORNERS:
            d = float(np.nanmax(np.abs(fix[q + c] - ref[q + c])))
            assert d <= LIMIT.get(q, LIMIT_DEFAULT), (q, c, d)


def test_each_term_moves_the_disc_or_the_rim(session):
    base = Model(load_phys(CAR, PARAMS, {f"effects.{e}": False for e in NEW}), "ref").run(session)
    two = Model(load_phys(CAR, PARAMS, {f"effects.{e}": e == "disc_surface" for e in NEW}), "ref").run(session)
    # the face runs hotter than the lumped disc while braking, by tens of degrees
    lead = np.nanmax(two["TDiscPredFL"] - base["TDiscPredFL"])
    assert 20.0 < lead < 400.0, lead
    for effect, channel in (("disc_ambient_radiation", "TDiscPredFL"), ("hub_conduction", "TRimPredFL"),
                            ("duct_air_heating", "TRimPredFL"), ("contact_patch", "TSurfPredRL"),
                            ("disc_sensor", "TDiscPredRR"), ("pad_mu_temperature", "TDiscPredFR"),
                            ("pad_node", "TDiscPredFL")):
        on = Model(load_phys(CAR, PARAMS, {f"effects.{e}": e in ("disc_surface", effect) for e in NEW}),
                   "ref").run(session)
        moved = float(np.nanmax(np.abs(on[channel] - two[channel])))
        assert moved > 0.2, (effect, moved)


def test_tread_ribs_keep_the_surface_mean(session):
    """MODEL.md T4: the ribs share the tread's heat by camber, but in the
    linear network their mean follows the mono-node balance; only the
    load-weighted road term moves it, a little (the rib split itself is
    checked by hand in tests/c/test_core_pad_ribs.c)."""
    off = {f"effects.{e}": False for e in NEW}
    mono = Model(load_phys(CAR, PARAMS, off), "ref").run(session)
    ribs = Model(load_phys(CAR, PARAMS, {**off, "effects.tread_ribs": True}), "ref").run(session)
    for c in CORNERS:
        surf = float(np.nanmax(np.abs(ribs["TSurfPred" + c] - mono["TSurfPred" + c])))
        liner = float(np.nanmax(np.abs(ribs["TLinerPred" + c] - mono["TLinerPred" + c])))
        assert 1e-4 < surf < 0.5, (c, surf)
        assert liner < 0.05, (c, liner)


def test_tpms_mount_pulls_the_reading_towards_the_rim(session):
    """MODEL.md TPMS lag: the body's mount on the rim, a share s of its
    conductance, moves the reading from the lagged gas towards the rim by
    s (T_rim - T_gas), lagged alike, and loads nothing (an observer), in both
    builds."""
    share, tau_s = 0.3, 15.0
    plain = load_phys(CAR, PARAMS, {"effects.tpms_lag": False})
    lag0 = load_phys(CAR, PARAMS, {"effects.tpms_lag": True, "tyre.tpms_rim_share": 0.0})
    lag = load_phys(CAR, PARAMS, {"effects.tpms_lag": True, "tyre.tpms_rim_share": share})
    for kind in ("ref", "fix"):
        gas, r0, rs = (Model(p, kind).run(session) for p in (plain, lag0, lag))
        for c in CORNERS:
            # an observer: the gas (through the pressure) and the rim are untouched
            assert float(np.nanmax(np.abs(rs["pTyrePred" + c] - gas["pTyrePred" + c]))) < 1e-6, (kind, c)
            assert float(np.nanmax(np.abs(rs["TRimPred" + c] - gas["TRimPred" + c]))) < 1e-3, (kind, c)
            # the reading's shift is s (T_rim - T_gas) through the same first-order lag
            pull = np.nan_to_num(gas["TRimPred" + c] - gas["TGasPred" + c])
            a = 0.01 / tau_s
            want = np.empty_like(pull)
            acc = 0.0
            for i, x in enumerate(share * pull):
                want[i] = acc
                acc += a * (x - acc)
            got = np.nan_to_num(rs["TGasPred" + c] - r0["TGasPred" + c])
            assert float(np.max(np.abs(pull))) > 2.0, (kind, c)  # the rim and gas differ
            assert float(np.max(np.abs(got - want))) < 0.05 * float(np.max(np.abs(want))) + 0.02, (kind, c)
