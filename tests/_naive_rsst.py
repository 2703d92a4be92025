"""Naive twins of the change point detector (RSST): loops and a full SVD per window.

`naive_rsst` follows the paper's Eqs. 1-3 literally, one sample and one dimension at a time:
it builds ``B(t)`` from ``seq(t-n) .. seq(t-1)`` and ``A(t)`` from ``r(t+g) .. r(t+g+n-1)``,
takes a full `numpy.linalg.svd` of each and measures every angle by an explicit projection.
It implements the same reading as `smcl.change_point` (both ``rsst_variant`` values and
``shape_stride``), so the two must agree. `NaiveAnnouncer` is `ChangeDetector`'s aggregation
and announcement one sample at a time, in numpy arrays.
"""

import numpy as np

from smcl.config import LearnerConfig

__all__ = ["NaiveAnnouncer", "naive_rsst", "naive_window_stats"]


def _seq(x, q, w):
    """``seq(q) = {x(q-w+1), ..., x(q)}^T`` (under Eq. 1)."""
    return x[q - w + 1 : q + 1]


def _r(x, q, w):
    """``r(q) = {x(q), ..., x(q+w-1)}^T`` (under Eq. 2)."""
    return x[q : q + w]


def _past_hankel(x, t, w, n):
    """Eq. 1: ``B(t) = [seq(t-n), ..., seq(t-1)]``."""
    return np.column_stack([_seq(x, t - n + j, w) for j in range(n)])


def _future_hankel(x, t, w, n, g):
    """Eq. 2 with the future starting at ``t + g``: ``[r(t+g), ..., r(t+g+n-1)]``."""
    return np.column_stack([_r(x, t + g + j, w) for j in range(n)])


def naive_window_stats(seg, silence):
    """Mean, std, slope (np.polyfit), robust spread, silent and flat of one window."""
    seg = np.asarray(seg, dtype=float)
    mean = float(np.mean(seg))
    var = float(np.mean((seg - mean) ** 2))
    slope = float(np.polyfit(np.arange(len(seg)), seg, 1)[0])
    steps = sorted(abs(seg[i + 1] - seg[i]) for i in range(len(seg) - 1))
    keep = max(1, len(seg) - 3)
    spread = float(np.mean(steps[:keep]))
    return {
        "mean": mean, "std": np.sqrt(var), "slope": slope, "spread": spread,
        "silent": float(np.mean(seg**2)) <= silence, "flat": var <= silence,
    }


def _naive_shape(H, stats, config):
    """Kept left singular vectors (as a list), their number l, and the structure weight."""
    w = config.hankel_window
    paper = config.rsst_variant == "paper"
    if stats["flat"]:
        if paper and not stats["silent"]:
            return [np.ones(w) / np.sqrt(w)], 1, 1.0
        return [], 0, (1.0 if paper else 0.0)
    if not paper:
        H = H - stats["mean"]  # every entry of the Hankel matrix is a sample of the window
    U, s, _ = np.linalg.svd(H, full_matrices=True)
    lam = np.zeros(w)
    lam[: len(s)] = s**2
    if paper:
        gaps = [lam[i] - lam[i + 1] for i in range(w - 1)]
        rank = int(np.argmax(gaps)) + 1
        struct = 1.0
    else:
        cap = max(1, w // 2)
        floor = 1e-6 * lam.mean() + 1e-300
        gaps = [np.log(lam[i] + floor) - np.log(lam[i + 1] + floor) for i in range(cap)]
        rank = int(np.argmax(gaps)) + 1
        rest = lam[rank:].sum() / (w - rank) + 0.1 * config.noise_floor**2 * config.hankel_columns
        ratio = lam[rank - 1] / max(rest, 1e-12 * lam.mean() + 1e-300)
        struct = float(np.clip(np.log10(max(ratio, 1e-300)) - 1.0, 0.0, 1.0))
    vectors = [U[:, i] for i in range(w)]
    return vectors, rank, struct


def _angle_term(ref, ref_rank, vectors, rank):
    """``mean_{i < rank} (1 - ||P_ref u_i||)`` with ``P_ref`` the span of ``ref[:ref_rank]``."""
    if rank == 0:
        return 0.0
    total = 0.0
    for u in vectors[:rank]:
        proj = sum(np.dot(v, u) * v for v in ref[:ref_rank]) if ref_rank else np.zeros_like(u)
        total += 1.0 - min(float(np.linalg.norm(proj)), 1.0)
    return total / rank


def naive_rsst(X, config=None):
    """Slow RSST: ``(T, d)`` scores, one sample and one dimension at a time."""
    config = config if config is not None else LearnerConfig()
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    T, d = X.shape
    w, n, g = config.hankel_window, config.hankel_columns, config.hankel_gap
    L = w + n - 1
    stride = config.shape_stride
    paper = config.rsst_variant == "paper"
    out = np.zeros((T, d))
    for j in range(d):
        x = X[:, j]
        runmax = 0.0
        for t in range(L, T - g - L + 1):
            kp, kf = t - L, t + g  # first samples of the past and future windows
            sp = naive_window_stats(x[kp : kp + L], config.silence_energy)
            sf = naive_window_stats(x[kf : kf + L], config.silence_energy)
            # the subspace of window k comes from window k - k % stride (k itself at stride 1)
            cp, cf = kp - kp % stride, kf - kf % stride
            B = _past_hankel(x, cp + L, w, n)  # B(t') with t' - L = cp
            A = _future_hankel(x, cf - g, w, n, g)  # A(t') with t' + g = cf
            vb, lb, qb = _naive_shape(B, naive_window_stats(x[cp : cp + L],
                                                            config.silence_energy), config)
            va, la, qa = _naive_shape(A, naive_window_stats(x[cf : cf + L],
                                                            config.silence_energy), config)
            both_silent = sp["silent"] and sf["silent"]
            if paper:
                raw = 1.0 if la == 0 else _angle_term(vb, lb, va, la)
                if both_silent:
                    raw = 0.0
                score = raw * abs(sf["mean"] - sp["mean"]) ** config.robust_power
                runmax = max(score, config.score_decay * runmax)
                out[t, j] = score / runmax if runmax > 0 else 0.0
                continue
            ref_a = max(la, 1) if lb > 0 else 0
            ref_b = max(lb, 1) if la > 0 else 0
            shape = max(_angle_term(vb, ref_a, va, la), _angle_term(va, ref_b, vb, lb))
            shape *= max(qa, qb)
            if la == 0 or lb == 0:  # a flat or silent window has no shape to compare
                shape = 0.0
            nu = config.noise_floor
            diff = sf["mean"] - sp["mean"]
            detrended = diff - (L + g) * 0.5 * (sp["slope"] + sf["slope"])
            tiny = 1e-300 if nu == 0 else 0.0
            level = min(abs(diff), abs(detrended)) / (sf["std"] + sp["std"] + nu + tiny)
            spread = abs(np.log((sf["spread"] + nu + tiny) / (sp["spread"] + nu + tiny)))
            p = config.robust_power
            lev = min(level / config.level_scale, 1e100) ** p
            spr = min(spread / config.spread_scale, 1e100) ** p
            score = max(shape, lev / (1 + lev), spr / (1 + spr))
            out[t, j] = 0.0 if both_silent else score
    return np.clip(out, 0.0, 1.0)


class NaiveAnnouncer:
    """`ChangeDetector`'s announcer fed one sample's RSST scores at a time (numpy arrays).

    ``step(scores, t)`` returns ``(t, dims, score)`` of an announcement, or None; ``aggregate``
    is the sample's trailing mean, ``np.add.reduce`` of the ring of the last ``w_c`` scores.
    """

    def __init__(self, config, d):
        self.c, self.d = config, d
        self.recent = np.zeros((config.change_window, d))
        self.n = 0
        self.search = None
        self.quiet = np.full(d, -1)
        self.armed = np.ones(d, dtype=bool)
        self.aggregate = None

    def step(self, scores, t):
        c = self.c
        self.recent[self.n % c.change_window] = scores
        self.n += 1
        n = min(self.n, c.change_window)
        agg = self.aggregate = np.add.reduce(self.recent[:n], axis=0) / n
        above = agg > c.change_threshold
        self.armed |= ~above & (t > self.quiet)
        live = above & self.armed
        if self.search is None:
            if live.any():
                self.search = {"start": t, "best_t": t, "best": float(agg[live].max()),
                               "dims": live.copy()}
            return None
        if live.any():
            self.search["dims"] |= live
            peak = float(agg[live].max())
            if peak > self.search["best"]:
                self.search["best"], self.search["best_t"] = peak, t
        s = self.search
        if t - s["best_t"] < c.peak_window and t - s["start"] < 2 * c.peak_window - 1:
            return None
        self.search = None
        self.armed &= ~s["dims"]
        self.quiet[s["dims"]] = s["best_t"] + c.refractory
        shift = (c.change_window - 1) // 2
        return s["best_t"] - shift, tuple(int(k) for k in np.flatnonzero(s["dims"])), s["best"]
