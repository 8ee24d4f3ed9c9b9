"""The lake campaign: sessions in their own weather, ingested with a session coordinate, and the
forecast protocol scored leave-sessions-out (the paper protocols stay on session 0)."""

from __future__ import annotations

import numpy as np
import pytest

from leeway.data import sea_state
from leeway.data.lake.ingest import ingest, session_dir
from leeway.data.lake.instruments import write_raw_logs
from leeway.data.lake.simulate import simulate, simulate_campaign
from leeway.data.readers.lake_logs import LogError, parse_utc
from leeway.data.windows import TEST, TRAIN, UNUSED, VALID, protocol_spec, windows_from_observations
from leeway.errors import ParamsError
from leeway.params import Params, load_params
from leeway.wind import power_law

SESSIONS = 4


@pytest.fixture(scope="module")
def campaign_params(short_params) -> Params:
    base = short_params.model_dump()
    base["experiment"]["sessions"] = SESSIONS
    return Params.model_validate(base)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory, campaign_params, objects):
    """(raw dir with one folder per session, the simulated sessions)."""
    p = campaign_params
    raw = tmp_path_factory.mktemp("campaign")
    runs = simulate_campaign(p.experiment, p.instruments, objects, p.seed)
    for k, (exp, run) in enumerate(runs):
        (raw / session_dir(k)).mkdir()
        write_raw_logs(run, objects, p.site, exp, p.instruments, p.seed, raw / session_dir(k), session=k)
    return raw, runs


@pytest.fixture(scope="module")
def campaign_obs(campaign, campaign_params, objects):
    p = campaign_params
    return ingest(campaign[0], objects, p.site, p.instruments, p.ingest)


def _windows(obs, objects, protocol, t_h=3):
    coef = np.tile([[1.1, 0.05]], (len(objects), 1))
    emb = np.zeros((len(objects), 384), np.float32)
    return windows_from_observations(obs, objects, coef, emb, protocol_spec(protocol, "leave_sessions_out", t_h, 10, 10),
                                     velocity_window_s=30.0)


def test_session_zero_is_the_papers_experiment_and_the_others_draw_their_own_weather(campaign, campaign_params,
                                                                                     objects):
    p = campaign_params
    _, runs = campaign
    e = p.experiment
    alone = simulate(e, p.instruments, objects, p.seed)
    assert np.array_equal(runs[0][1].east, alone.east) and runs[0][0] == e
    lo, hi = e.session_wind_speed_scale
    froms = []
    for k, (ek, run) in enumerate(runs[1:], start=1):
        for name, v in run.coefficients.items():            # the same objects: the same hidden coefficients
            assert np.array_equal(v, alone.coefficients[name]), name
        scale = ek.wind_speed_max_mps / e.wind_speed_max_mps
        assert lo <= scale <= hi and np.isclose(ek.wind_speed_min_mps / e.wind_speed_min_mps, scale)
        # the chop grows from the session's own wind: never above the fetch-limited sea of its strongest 10 m wind
        w10 = power_law(ek.wind_speed_max_mps, p.instruments.anemometer_height_m, 10.0, 0.10)
        ua = sea_state.adjusted_wind(w10)
        assert 0 < run.wave_height_m.min() and run.wave_height_m.max() <= sea_state.height_period(
            sea_state.limit(ua, ek.fetch_m), ua)[0] * (1 + 1e-9)
        turn = (ek.wind_from_deg - e.wind_from_deg + 180) % 360 - 180
        assert abs(turn) <= e.session_wind_from_spread_deg
        assert e.session_gust_intensity[0] <= ek.gust_intensity <= e.session_gust_intensity[1]
        assert parse_utc(ek.start_utc) - parse_utc(e.start_utc) == pytest.approx(k * e.session_spacing_h * 3600)
        assert run.env.wind_speed_ref.max() <= ek.wind_speed_max_mps + 1e-9
        froms.append(ek.wind_from_deg)
    assert len(set(np.round(froms, 3))) == len(froms)      # each session its own weather


def test_a_campaign_is_ingested_as_one_trajectory_per_object_and_session(campaign, campaign_obs, campaign_params,
                                                                         objects):
    raw, _ = campaign
    obs = campaign_obs
    ids = [o.id for o in objects]
    assert obs.session.values.tolist() == [k for k in range(SESSIONS) for _ in ids]
    assert [str(x) for x in obs.object_type.values] == ids * SESSIONS
    assert obs.attrs["sessions"] == SESSIONS and len(obs.attrs["session_start_utc"].split("; ")) == SESSIONS
    # session 0 alone, as a single-session folder, gives the same trajectories
    p = campaign_params
    one = ingest(raw / session_dir(0), objects, p.site, p.instruments, p.ingest)
    n = int(one.rowSize.sum())
    for v in ("east_m", "north_m", "wind_east_mps", "current_north_mps", "real_fix"):
        assert np.array_equal(obs[v].values[:n], one[v].values), v
    assert "session" not in one


def test_session_folders_with_a_gap_or_beside_loose_logs_are_refused(campaign, campaign_params, objects, tmp_path):
    import shutil

    p = campaign_params
    raw, _ = campaign
    gap = tmp_path / "gap"
    for k in (0, 2):
        shutil.copytree(raw / session_dir(k), gap / session_dir(k))
    with pytest.raises(LogError, match=r"expected \['session_00', 'session_01'\]"):
        ingest(gap, objects, p.site, p.instruments, p.ingest)
    both = tmp_path / "both"
    shutil.copytree(raw / session_dir(0), both / session_dir(0))
    shutil.copy(raw / session_dir(0) / "wind.csv", both / "wind.csv")
    with pytest.raises(LogError, match="both a wind.csv and session folders"):
        ingest(both, objects, p.site, p.instruments, p.ingest)


@pytest.mark.parametrize("protocol", ["forecast", "forecast_new_object"])
def test_leave_sessions_out_never_trains_or_validates_on_a_test_session(campaign_obs, objects, protocol):
    w = _windows(campaign_obs, objects, protocol)
    obj, ses, role = w.window_object.values, w.window_session.values, w.role.values
    test_sessions = set()
    for k in range(w.sizes["fold"]):
        s = {c: set(ses[role[k] == c].tolist()) for c in (TRAIN, VALID, TEST)}
        assert s[TRAIN] and s[VALID] and s[TEST]
        assert not s[TRAIN] & s[TEST] and not s[TRAIN] & s[VALID] and not s[VALID] & s[TEST]
        assert (obj[role[k] == TEST] == k).all()                     # the fold scores its held-out object
        # no window of a test or validation session trains, whichever object it belongs to
        assert not (role[k][np.isin(ses, list(s[TEST] | s[VALID]))] == TRAIN).any()
        if protocol == "forecast":
            assert (obj[role[k] == VALID] == k).all()                # validation looks like the test
            assert (obj[role[k] == TRAIN] == k).any()                # the object's own leeway, other sessions
        else:
            nxt = (k + 1) % w.sizes["fold"]
            assert (obj[role[k] == VALID] == nxt).all()
            assert not np.isin(obj[role[k] == TRAIN], [k, nxt]).any()    # both objects unseen in training
        test_sessions |= s[TEST]
    assert test_sessions == set(range(SESSIONS))                    # the sessions take turns
    assert (role == UNUSED).any()


def test_the_paper_protocol_runs_on_session_zero_as_the_single_session_experiment(campaign, campaign_obs,
                                                                                  campaign_params, objects):
    p = campaign_params
    one = ingest(campaign[0] / session_dir(0), objects, p.site, p.instruments, p.ingest)
    coef = np.tile([[1.1, 0.05]], (len(objects), 1))
    emb = np.zeros((len(objects), 384), np.float32)
    for pr in ("paper", "paper_random"):
        camp = _windows(campaign_obs, objects, pr)
        alone = windows_from_observations(one, objects, coef, emb, protocol_spec(pr, "own_history", 3, 10, 10),
                                          velocity_window_s=30.0)
        assert (camp.window_session.values == 0).all()
        for v in ("x_enc", "x_enc_aug", "y_out", "role", "forcing_integral", "x_mean", "origin_time_s"):
            assert np.array_equal(camp[v].values, alone[v].values), (pr, v)


def test_too_few_sessions_for_the_folds_are_refused_at_params_load_and_by_the_windows(tmp_path, campaign_obs,
                                                                                      objects):
    path = tmp_path / "params.yaml"
    path.write_text("experiment:\n  sessions: 2\n")
    with pytest.raises(ParamsError, match=r"experiment.sessions = 2: datasets.lake.folds .* needs at least 3 sessions"):
        load_params(path)
    path.write_text("datasets:\n  lake:\n    source: {kind: lake, raw_dir: data/raw/lake}\n"
                    "    coefficients_from: data/coefficients\n    folds: {rule: own_history, new_object: true}\n")
    with pytest.raises(ParamsError, match="new_object is the leave_sessions_out variant"):
        load_params(path)
    # a user's campaign (not the simulator's folder) is checked where its sessions are known: the windows
    two = campaign_obs.isel(trajectory=np.flatnonzero(campaign_obs.session.values < 2),
                            obs=np.flatnonzero(np.repeat(campaign_obs.session.values < 2, campaign_obs.rowSize.values)))
    with pytest.raises(ParamsError, match=r"leave_sessions_out with test_sessions 1 and validation_sessions 1 needs "
                                          r"windows of at least 3 campaign sessions"):
        _windows(two, objects, "forecast")


def test_the_new_object_variant_runs_on_its_own_horizons_and_refuses_one_the_windows_lack(tmp_path):
    import yaml

    def params(t_hs):
        base = Params().model_dump()
        base["datasets"]["lake"]["folds"] |= {"new_object": True, "new_object_t_h": t_hs}
        return base

    lake = lambda t_hs: Params.model_validate(params(t_hs)).dataset("lake")
    d = lake([10, 3])
    assert d.t_hs("forecast_new_object") == [3, 10] and d.t_hs("forecast") == [1, 3, 5, 10]
    assert [t for t, pr in d.combos() if pr == "forecast_new_object"] == [3, 10]
    assert [t for t, pr in d.combos() if pr == "forecast"] == [1, 3, 5, 10]
    assert lake(None).t_hs("forecast_new_object") == [1, 3, 5, 10]
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params([2])))
    with pytest.raises(ParamsError, match=r"folds.new_object_t_h = \[2\]: \[2\] not in windows.t_h"):
        load_params(path)


def test_a_new_object_whose_kind_no_training_object_shares_gets_the_law_of_every_training_object(campaign_obs,
                                                                                                 objects):
    from leeway.models.baselines import fit_windows, recent_error_fit

    w = _windows(campaign_obs, objects, "forecast_new_object")
    kinds = sorted({o.kind for o in objects})
    groups = np.array([kinds.index(o.kind) for o in objects])
    # fold 3 holds out both rigid objects (3 and its validation object 4): no training window of its kind
    assert groups[3] == groups[4] and not (groups[w.window_object.values[w.role.values[3] == TRAIN]] == groups[3]).any()
    assert np.array_equal(fit_windows(w, 3, groups), np.flatnonzero(w.role.values[3] == TRAIN))
    assert np.isfinite(recent_error_fit(w, groups)[0]).all()
    # a fold that trains on its kind fits that kind alone
    k = 2
    assert (groups[w.window_object.values[fit_windows(w, k, groups)]] == groups[k]).all()


def test_the_ridge_correction_runs_on_the_new_object_variant_fitted_without_the_test_or_validation_object(
        campaign_obs, objects, campaign_params):
    from leeway.models.drift.data import load_fold_data
    from leeway.models.ridge import ridge_folds

    w = _windows(campaign_obs, objects, "forecast_new_object")
    d = load_fold_data(w, campaign_params.train.common.val_fraction, None)
    r = ridge_folds(d)
    n_obj = len(objects)
    for k in range(len(d.folds)):
        tr = np.unique(d.train_idx[k][d.train_idx[k] < d.n_windows])
        held = {k, (k + 1) % n_obj}                         # the test object and its validation object
        assert not held & set(w.window_object.values[tr].tolist())
        assert set(w.window_object.values[d.val_idx[k]].tolist()) == {(k + 1) % n_obj}
        assert r["preds"][k].shape[1] == len(d.test_idx[k]) and np.isfinite(r["preds"][k]).all()
