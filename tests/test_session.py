import numpy as np
import pytest

from app.behaviors import Avoid, Wander
from app.session import Session, SessionStats, StepRecord
from smcl.behavior import Behavior
from smcl.errors import ConfigError, InputError


class RecordingLearner:
    """Stands in for smcl's learner: records what it is given, emits an event now and then."""

    def __init__(self):
        self.inputs = []

    def update(self, x):
        self.inputs.append(x)
        return ["tick"] if len(self.inputs) % 50 == 0 else []


class Spy(Behavior):
    """A behavior that never wins and records what it is shown."""

    def __init__(self):
        super().__init__("spy", 2, activation=-1.0)
        self.seen = []

    def step(self, sensors, t):
        self.seen.append((sensors, t))


class Counter:
    def __init__(self):
        self.resets = self.closes = 0
        self.records = []
        self.events = []

    def on_reset(self, session):
        self.resets += 1

    def on_step(self, session, record, events):
        self.records.append(record)
        self.events.extend(events)

    def on_close(self, session):
        self.closes += 1


def test_step_record_follows_the_documented_convention():
    learner = RecordingLearner()
    spy = Spy()
    watch = Counter()
    with Session(seed=3, learner=learner, behaviors=[Avoid(), Wander(), spy],
                 observers=[watch]) as s:
        obs0 = s.obs.copy()
        records = [s.step() for _ in range(200)]
    dt = s.config.control_dt
    first = records[0]
    assert isinstance(first, StepRecord)
    np.testing.assert_array_equal(first.obs, obs0)
    for k, r in enumerate(records):
        assert r.step == k and r.sim_time == pytest.approx(k * dt)
        assert r.obs.shape == (8,) and r.action.shape == (2,) and r.sm.shape == (10,)
        np.testing.assert_array_equal(r.sm, np.r_[r.obs, r.action])  # sm_t = [obs_t, u_t]
        assert r.info["sim_time"] == pytest.approx(r.sim_time)  # info is of time t as well
        assert r.winner in ("avoid", "wander")
        assert set(r.activations) == {"avoid", "wander", "spy"}
    # obs_{t+1} is what the world returned after applying u_t
    for a, b in zip(records, records[1:], strict=False):
        assert b.sim_time > a.sim_time
    # the learner and the behaviors see only numbers, never the ground truth
    assert len(learner.inputs) == 200
    for x, r in zip(learner.inputs, records, strict=True):
        assert type(x) is np.ndarray and x.shape == (10,)
        np.testing.assert_array_equal(x, r.sm)
    for sensors, t in spy.seen:
        assert type(sensors) is np.ndarray and sensors.shape == (8,)
        assert isinstance(t, float)
    # observers: one reset, every step, the learner's events, one close
    assert watch.resets == 1 and watch.closes == 1 and len(watch.records) == 200
    assert watch.events == ["tick"] * 4


def test_same_seed_same_session_and_different_seed_different_session():
    def stream(seed):
        with Session(seed=seed) as s:
            recs = [s.step() for _ in range(300)]
        return np.array([r.sm for r in recs]), np.array([r.info["pose"] for r in recs])

    sm_a, pose_a = stream(4)
    sm_b, pose_b = stream(4)
    sm_c, pose_c = stream(5)
    np.testing.assert_array_equal(sm_a, sm_b)
    np.testing.assert_array_equal(pose_a, pose_b)
    assert not np.array_equal(pose_a, pose_c)


def test_wander_turn_schedule_comes_from_the_session_seed():
    def turns(seed):
        wander = Wander(period=5.0)
        with Session(seed=seed, behaviors=[Avoid(), wander]) as s:
            s.run(steps=500)
        return wander.turns

    assert turns(1) == turns(1)
    assert turns(1) != turns(2)
    assert [t for t, _, _ in turns(1)] == pytest.approx([5.0, 10.0, 15.0, 20.0])


def test_run_summary_and_its_arguments():
    learner = RecordingLearner()
    with Session(seed=0, learner=learner) as s:
        out = s.run(steps=400)
        assert out["steps"] == 400 and out["total_steps"] == 400
        assert out["sim_seconds"] == pytest.approx(20.0)
        assert out["seed"] == 0 and out["events"] == 8
        assert sum(out["winners"].values()) == pytest.approx(1.0)
        assert out["steps_per_second"] > 0 and out["real_time_factor"] > 0
        out = s.run(minutes=0.1)
        assert out["steps"] == 120 and out["total_steps"] == 520
        assert "encounters" in out["stats"]
        with pytest.raises(InputError, match="exactly one"):
            s.run()
        with pytest.raises(InputError, match="exactly one"):
            s.run(steps=1, minutes=1)
        with pytest.raises(InputError, match="steps"):
            s.run(steps=-1)
    with pytest.raises(InputError, match="closed"):
        s.step()


def test_bad_session_arguments():
    with pytest.raises(ConfigError, match="seed"):
        Session(seed=-1)
    with pytest.raises(ConfigError, match="update"):
        Session(learner=object())


class Still(Behavior):
    def __init__(self):
        super().__init__("still", 2, activation=1.0)

    def step(self, sensors, t):
        self.command = np.zeros(2)


def test_stats_count_a_still_robot_as_stuck_and_a_wandering_one_as_moving():
    with Session(seed=0, behaviors=[Still()]) as s:
        st = s.run(steps=200)["stats"]
    assert st["stuck_fraction"] == pytest.approx(1.0)
    assert st["encounters"] == {}
    with Session(seed=0) as s:
        st = s.run(minutes=2)["stats"]
    assert st["stuck_avoid_fraction"] < 0.05
    assert st["overlap_steps"] == 0 and st["min_distance"] > 0
    assert sum(st["encounters"].values()) >= 5
    for kind, prof in st["per_type"].items():
        assert prof["count"] == st["encounters"][kind]
        assert len(prof["mean_obs"]) == 8 and len(prof["mean_action"]) == 2
        assert prof["median_steps"] >= 20


def test_encounter_type_rules():
    stats = SessionStats(corner_time=1.0)

    class FakeSession:
        class config:  # noqa: N801
            control_hz = 20.0

        class arbiter:  # noqa: N801
            behaviors = []

    stats.on_reset(FakeSession)
    types = ["none"] * 5 + ["wall"] * 30 + ["corner"] * 25 + ["wall"] * 10
    types += ["none"] * 3  # Wander takes over here
    types += ["cube"] * 40 + ["cylinder"] * 10
    for k, kind in enumerate(types):
        winner = "wander" if 70 <= k < 73 else "avoid"
        rec = StepRecord(k, k * 0.05, np.zeros(8), np.ones(2), np.zeros(10),
                         {"pose": np.array([k * 0.01, 0.0, 0.0]), "nearest_type": kind,
                          "nearest_distance": 0.02}, winner, {})
        stats.on_step(FakeSession, rec, [])
    stats.on_close(FakeSession)
    assert [e.type for e in stats.encounters] == ["corner", "cube"]
    assert [e.length for e in stats.encounters] == [70, 50]


def test_summary_is_strict_json():
    import json

    with Session(seed=2) as s:
        out = s.run(steps=300)
    json.dumps(out, allow_nan=False)  # raises on NaN or inf
    with Session(seed=2) as s:
        out = s.run(steps=0)
    assert out["stats"]["min_distance"] is None
    json.dumps(out, allow_nan=False)


def test_notify_hands_events_between_steps_to_the_observers_that_take_them():
    from conftest import QuietObserver

    from app.session import notify_observers

    class Taker(QuietObserver):
        def __init__(self):
            self.got = []

        def on_events(self, session, events):
            self.got.append((session, list(events)))

    class Other(QuietObserver):  # no on_events: skipped, not an error
        pass

    a, b = Taker(), Taker()
    with Session(seed=0, behaviors=[Avoid(), Wander()], observers=[a, Other(), b]) as s:
        s.notify([])
        s.notify(["x", "y"])
        assert s.n_events == 2
    assert a.got == b.got == [(s, ["x", "y"])]
    stand_in = object()
    notify_observers([a, Other()], stand_in, ["z"])
    notify_observers([a], stand_in, [])
    assert a.got[-1] == (stand_in, ["z"]) and len(a.got) == 2
