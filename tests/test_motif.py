import numpy as np
import pytest

from smcl.datasets.motifs import planted_motifs
from smcl.memory import Window
from smcl.motif import constrained_motif_discovery, extend_seed

L_MIN, L_MAX, W_HAT = 40, 400, 8


def _window(X, t, start_offset=0):
    start = t - L_MAX + start_offset
    return Window.cut(X[start : start + 2 * L_MAX], start, t, w_hat=W_HAT, flat_tol=0.1)


def _cmd(working, new, **kw):
    return constrained_motif_discovery(working, new, n_sensors=8, l_min=L_MIN, l_max=L_MAX,
                                       w_hat=W_HAT, zeta=0.2, **kw)


@pytest.fixture(scope="module")
def stream():
    return planted_motifs(l_min=L_MIN, n_occurrences=4, seed=11)


def _overlap(a, b):
    return max(0, min(a[1], b[1]) - max(a[0], b[0]))


@pytest.mark.parametrize("rule", ["frontier", "mean"])
def test_extension_recovers_a_planted_copy(rule):
    rng = np.random.default_rng(0)
    a = rng.standard_normal(300)
    b = rng.standard_normal(300)
    pattern = np.sin(np.arange(60) / 4.0) * 2
    a[100:160] = pattern + 0.01 * rng.standard_normal(60)
    b[30:90] = pattern + 0.01 * rng.standard_normal(60)
    got = extend_seed(a, b, 120, 50, W_HAT, threshold=0.3, l_max=L_MAX, rule=rule)
    i0, i1, j0, j1 = got
    assert j0 - i0 == -70 and i1 - i0 == j1 - j0
    if rule == "frontier":  # stops where the copy ends, within a seed length
        assert abs(i0 - 100) <= W_HAT and abs(i1 - 160) <= W_HAT
    else:  # the mean rule also takes in some of the unrelated neighbours
        assert i0 <= 100 + W_HAT and i1 >= 160 - W_HAT
    assert extend_seed(a, b, 0, 200, W_HAT, threshold=1e-6, l_max=L_MAX) is None


def test_extension_respects_l_max_and_stream_overlap():
    rng = np.random.default_rng(1)
    a = rng.standard_normal(500)
    i0, i1, _, _ = extend_seed(a, a.copy(), 200, 200, W_HAT, 1.0, l_max=120)
    assert i1 - i0 == 120
    # same stream, instances 50 samples apart: may not grow beyond 50 samples
    x = np.tile(rng.standard_normal(50), 10)
    i0, i1, j0, j1 = extend_seed(x, x, 100, 150, W_HAT, 1.0, l_max=400, shift=0)
    assert i1 - i0 <= 50 and (i1 <= j0 or j1 <= i0)


def test_cmd_finds_a_sensorimotor_motif_where_two_instances_sit(stream):
    occ = [o for o in stream.occurrences if o.type == "sm0"]
    w = _window(stream.X, occ[0].start + 10)
    new = _window(stream.X, occ[1].start + 10)
    result = _cmd([w], new)
    assert result.found and result.partner is w
    motif = result.motifs[0]
    assert motif.kind == "sensorimotor" and motif.i1 - motif.i0 >= L_MIN
    assert set(motif.dims) & set(stream.dims["sm0"])
    assert any(d < 8 for d in motif.dims) and any(d >= 8 for d in motif.dims)
    got_new = (new.start + motif.i0, new.start + motif.i1)
    got_w = (w.start + motif.j0, w.start + motif.j1)
    assert _overlap(got_new, (occ[1].start, occ[1].stop)) >= 0.5 * (got_new[1] - got_new[0])
    assert _overlap(got_w, (occ[0].start, occ[0].stop)) >= 0.5 * (got_w[1] - got_w[0])
    np.testing.assert_array_equal(motif.x, new.data[motif.i0 : motif.i1, list(motif.dims)])


@pytest.mark.parametrize("name, kind", [("p0", "perceptual"), ("m0", "motor")])
def test_perceptual_and_motor_patterns_are_found_but_dropped(stream, name, kind):
    occ = [o for o in stream.occurrences if o.type == name]
    dropped = 0
    for a, b in [(0, 1), (1, 2), (2, 3)]:
        w = _window(stream.X, occ[a].start + 10)
        new = _window(stream.X, occ[b].start + 10)
        result = _cmd([w], new)
        for motif in result.motifs:  # whatever is found, it is not this pattern
            got = (new.start + motif.i0, new.start + motif.i1)
            assert _overlap(got, (occ[b].start, occ[b].stop)) < 0.5 * (got[1] - got[0])
        dropped += result.dropped[kind]
    assert dropped >= 1


def test_constant_dimensions_are_ignored_and_constant_motors_put_back(stream):
    occ = [o for o in stream.occurrences if o.type == "sm1"]
    X = stream.X.copy()
    X[:, 9] = 0.5  # motor 9 constant everywhere: trivial, then put back
    X[:, 0] = 0.0  # sensor 0 silent everywhere
    w = _window(X, occ[0].start + 10)
    new = _window(X, occ[1].start + 10)
    assert new.constant[9] and new.constant[0]
    result = _cmd([w], new)
    assert result.found
    motif = result.motifs[0]
    assert 9 in motif.dims and motif.constant_dims == (9,) and 0 not in motif.dims
    np.testing.assert_array_equal(motif.x[:, list(motif.dims).index(9)], 0.5)


def test_overlapping_windows_give_no_trivial_self_match():
    rng = np.random.default_rng(5)
    X = np.zeros((2000, 10))
    X[:, 0] = np.cumsum(rng.standard_normal(2000))  # non-recurring, everywhere
    X[:, 8] = np.cumsum(rng.standard_normal(2000))
    w = _window(X, 800)
    new = _window(X, 850)  # the same stretch, 50 samples later
    result = _cmd([w], new)
    for motif in result.motifs:
        a = (new.start + motif.i0, new.start + motif.i1)
        b = (w.start + motif.j0, w.start + motif.j1)
        assert _overlap(a, b) == 0


def test_all_windows_adds_a_motif_per_partner(stream):
    occ = [o for o in stream.occurrences if o.type == "sm0"]
    ws = [_window(stream.X, o.start + 10) for o in occ[:2]]
    new = _window(stream.X, occ[2].start + 10)
    first = _cmd(ws, new)
    every = _cmd(ws, new, all_windows=True)
    assert first.found and len(first.motifs) <= len(every.motifs)
    assert first.compared <= every.compared == 2


def test_explained_stretches_do_not_stop_the_search(stream):
    occ = [o for o in stream.occurrences if o.type == "sm0"]
    first, second = (_window(stream.X, o.start + 10) for o in occ[:2])
    new = _window(stream.X, occ[2].start + 10)
    plain = _cmd([first, second], new)
    assert plain.found and plain.partner is first
    # the instance in the first window already belongs to a concept: the search goes on
    taken = (occ[0].start, occ[0].stop)

    def explained(o, dims):
        return min(o[1], taken[1]) - max(o[0], taken[0]) > 0

    result = _cmd([first, second], new, explained=explained)
    assert result.dropped["explained"] >= 1 and result.found
    for motif, partner in zip(result.motifs, result.partners, strict=True):
        assert not explained((partner.start + motif.j0, partner.start + motif.j1), motif.dims)
    nothing = _cmd([first, second], new, explained=lambda o, dims: True)
    assert not nothing.found and nothing.dropped["explained"] >= 2


def test_rest_level_flat_stretches_are_trivial_and_steady_levels_are_not():
    x = np.zeros((400, 2))
    x[100:300, 0] = 0.4  # a surface followed at a steady distance
    x[:, 1] = 1.0  # cruising motor...
    x[150:200, 1] = np.linspace(1.0, -1.0, 50)  # ...with one turn
    flat = Window.cut(x, 0, 200, w_hat=W_HAT, flat_tol=0.1, trivial="flat")
    rest = Window.cut(x, 0, 200, w_hat=W_HAT, flat_tol=0.1, trivial="rest")
    assert flat.flat[0, 150] and not rest.flat[0, 150]  # steady 0.4: trivial only when "flat"
    assert flat.flat[0, 10] and rest.flat[0, 10]  # silence (the rest level 0) is trivial
    assert rest.flat[1, 10] and not rest.flat[1, 160]  # cruising is; the turn is not
    noisy = Window.cut(np.random.default_rng(0).standard_normal((400, 1)), 0, 200, w_hat=W_HAT,
                       flat_tol=0.1, trivial="rest")
    assert not noisy.flat.any()  # no value repeats: no rest level


@pytest.mark.parametrize("kind", ["noise", "offset", "steps"])
def test_window_moments_are_numpys_to_the_bit(kind):
    """`Window.cut`'s subsequence means and deviations: those of numpy's mean and std over the
    sliding view, bit for bit and in its layout (the learner's numbers rest on them)."""
    from numpy.lib.stride_tricks import sliding_window_view

    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.standard_normal((600, 4)) * 10.0 ** rng.uniform(-3, 3)
        if kind == "offset":
            x += 1e6
        elif kind == "steps":
            x = np.round(x, 1) * (rng.random((600, 1)) < 0.5)
        for w_hat in (1, 7, 24):
            w = Window.cut(x, 0, 300, w_hat=w_hat, flat_tol=0.1, trivial="rest")
            subs = sliding_window_view(x, w_hat, axis=0)
            mean, std = subs.mean(axis=2).T, subs.std(axis=2).T
            assert w.sub_mean.tobytes("A") == mean.tobytes("A")
            assert w.sub_std.tobytes("A") == std.tobytes("A")
            assert w.sub_mean.strides == mean.strides and w.sub_std.strides == std.strides


def test_seed_span_keeps_motifs_at_the_change_point(stream):
    occ = stream.of_type("sm0")
    w = _window(stream.X, occ[0].start + 10)
    new = _window(stream.X, occ[1].start + 10)  # the change point: sm0 starts just before it
    span = (L_MAX - L_MIN, L_MAX + L_MIN)
    near = _cmd([w], new, seed_span=span)
    assert near.found
    for m in near.motifs:
        assert m.i0 < span[1] and m.i1 > span[0]
        got = (new.start + m.i0, new.start + m.i1)
        assert _overlap(got, (occ[1].start, occ[1].stop)) >= 0.5 * (got[1] - got[0])
    # seeds only where the new window holds nothing of sm0: no motif of it
    away = _cmd([w], new, seed_span=(0, L_MIN))
    assert not any(_overlap((new.start + m.i0, new.start + m.i1), (occ[1].start, occ[1].stop))
                   for m in away.motifs)


@pytest.mark.parametrize("burst, crosses", [(1, True), (2, False), (40, False)])
def test_frontier_gap_passes_short_disagreements_only(burst, crosses):
    rng = np.random.default_rng(5)
    x = np.cumsum(rng.standard_normal(600)) * 0.1
    y = x.copy()
    # a disagreement in the middle of an exact copy: the frontier (W_HAT-long means) is above
    # the threshold for burst + W_HAT - 1 steps, passed through when that is at most W_HAT
    y[300 : 300 + burst] += 3.0
    seed = 200
    plain = extend_seed(x, y, seed, seed, W_HAT, 0.05, l_max=400, rule="frontier")
    gap = extend_seed(x, y, seed, seed, W_HAT, 0.05, l_max=400, rule="frontier_gap")
    assert plain[1] <= 300 + W_HAT  # the plain frontier stops at the disagreement
    assert (gap[1] > 300 + burst + W_HAT) is crosses
    assert gap[0] <= plain[0] and gap[1] >= plain[1]


def test_pair_quantiles_of_all_dimensions_are_pair_quantile_of_each():
    """The batched d_x (one numpy pass over the dimensions) is the per-dimension one, to the bit."""
    from smcl.motif import pair_quantile, pair_quantiles

    rng = np.random.default_rng(2)
    a = np.cumsum(rng.standard_normal((700, 6)), axis=0)
    b = np.cumsum(rng.standard_normal((650, 6)), axis=0)
    a[:, 2] = 0.0
    b[100:300, 2] = 1.0
    dims = np.array([0, 2, 3, 5])
    for q in (0.5, 0.97, 1.0):
        got = pair_quantiles(a, b, dims, 12, q)
        assert [float(x) for x in got] == [pair_quantile(a[:, k], b[:, k], 12, q) for k in dims]


@pytest.mark.parametrize("kind", ["noise", "integers", "offset", "silent"])
def test_pair_quantiles_filtering_by_moments_keeps_every_bit(kind):
    """The moment bounds leave out only pairs below the quantile: the same numbers to the bit,
    on ties (integer data), a large common offset (the bounds cancel), silent stretches, and
    lattices shorter than QUANTILE_LATTICE."""
    from smcl.motif import pair_quantile, pair_quantiles

    rng = np.random.default_rng(7)
    for _ in range(25):
        la, lb = (int(v) for v in rng.integers(20, 700, 2))
        d = int(rng.integers(1, 5))
        m = int(rng.integers(2, min(la, lb, 30)))
        if kind == "noise":
            a, b = rng.standard_normal((la, d)), rng.standard_normal((lb, d))
        elif kind == "integers":
            a = rng.integers(0, 3, (la, d)).astype(float)
            b = rng.integers(0, 3, (lb, d)).astype(float)
        elif kind == "offset":
            a = np.cumsum(rng.standard_normal((la, d)), axis=0) + 1e6
            b = np.cumsum(rng.standard_normal((lb, d)), axis=0) + 1e6
        else:
            a, b = np.zeros((la, d)), np.zeros((lb, d))
            a[la // 3 : la // 2] = 1.0
            b[: lb // 4] = rng.standard_normal((lb // 4, d))
        for q in (0.0, 0.5, 0.97, 0.999, 1.0):
            got = pair_quantiles(a, b, np.arange(d), m, q)
            assert [float(x) for x in got] == [pair_quantile(a[:, k], b[:, k], m, q)
                                               for k in range(d)]


def test_quantile_of_the_top_entries_is_np_quantile():
    """d_x's quantile read from the computed entries alone: np.quantile's bits, for any q (both
    sides of numpy's gamma = 0.5 switch), ties, and columns whose stand-ins reach the order
    statistics (the general way)."""
    from smcl.motif import _quantile_of_top

    rng = np.random.default_rng(5)
    for _ in range(300):
        n, nd = int(rng.integers(2, 400)), int(rng.integers(1, 5))
        q = float(rng.choice([rng.random(), 0.97, 0.999, 1.0, 0.5]))
        keep = rng.random((n, nd)) < rng.random()
        values = np.round(rng.random((n, nd)) * rng.choice([3, 1000]), int(rng.integers(0, 4)))
        p, k = np.nonzero(keep)
        d = np.full((n, nd), -1.0)
        d[p, k] = values[p, k]
        got = _quantile_of_top(values[p, k], p, k, n, nd, q)
        assert got.tobytes() == np.quantile(d, q, axis=0).tobytes()


def test_window_quantiles_keep_the_lattice_with_the_window(stream):
    """CMD's d_x through the windows' kept lattices: pair_quantiles of their data, twice."""
    from smcl.motif import pair_quantiles, window_quantiles

    X = stream.X
    new, w = _window(X, 1500), _window(X, 900)
    dims = np.array([0, 1, 3, 8, 9])
    for _ in range(2):
        got = window_quantiles(new, w, dims, W_HAT, 0.97)
        assert got.tobytes() == pair_quantiles(new.data, w.data, dims, W_HAT, 0.97).tobytes()
    assert any(key[0] == "lattice" for key in w.tables)


def _whole_side_steps(sq, xa, xb, flat_x, flat_y, m, threshold, rule):
    """The frontier rules over the whole side at once (the arrays of the first version)."""
    e = (xa - xb) ** 2
    csum = np.concatenate([[0.0], np.cumsum(np.concatenate([sq, e]))])
    n = xa.shape[0]
    ends = np.arange(m + 1, m + n + 1)
    cost = (csum[ends] - csum[ends - m]) / m

    def long_runs(flags):
        idx = np.arange(flags.shape[0])
        return (idx - np.maximum.accumulate(np.where(flags, -1, idx))) > m

    if flat_x is not None:
        cost[long_runs(flat_x & flat_y)] = np.inf
    above = cost >= threshold
    if rule == "frontier":
        first = np.flatnonzero(above)
        return int(first[0]) if first.size else n
    stops = np.flatnonzero(long_runs(above) | np.isinf(cost))
    stop = int(stops[0]) if stops.size else n
    below = np.flatnonzero(~above[:stop])
    return int(below[-1]) + 1 if below.size else 0


@pytest.mark.parametrize("rule", ["frontier", "frontier_gap"])
def test_frontier_steps_are_those_of_the_whole_side(rule):
    """Step by step over a short prefix, then in growing array chunks: the steps (and costs)
    of the whole side's arrays, bit for bit, whether the rule stops early or late."""
    from smcl.motif import _frontier_steps

    rng = np.random.default_rng(5)
    m = 8
    for trial in range(400):
        n = int(rng.integers(0, 400))
        xa = np.cumsum(rng.standard_normal(n)) * 0.1
        xb = xa + rng.standard_normal(n) * rng.choice([0.01, 0.1, 1.0])
        sq = rng.random(m) * 0.01
        flats = None
        if trial % 2:
            flats = (rng.random(n) < rng.choice([0.2, 0.9]), rng.random(n) < 0.9)
        threshold = float(rng.choice([1e-3, 1e-2, 0.05, 0.5, 10.0]))
        fx, fy = flats if flats else (None, None)
        steps, cost = _frontier_steps(sq, xa, xb, fx, fy, m, threshold, rule)
        assert steps == _whole_side_steps(sq, xa, xb, fx, fy, m, threshold, rule)
        e = (xa - xb) ** 2
        csum = np.concatenate([[0.0], np.cumsum(np.concatenate([sq, e]))])
        whole = (csum[m + 1 : m + n + 1] - csum[1 : n + 1]) / m
        finite = np.isfinite(cost[:steps])
        assert cost[:steps][finite].tobytes() == whole[:steps][finite].tobytes()
