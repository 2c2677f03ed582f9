"""Independent references for non-smooth (hybrid) dynamics: closed forms and hand-written
event-driven SciPy integrations, the ground truth of issue 8's correctness targets.

Nothing here imports dynsim. Each SciPy reference switches modes by hand: it integrates one
mode (a smooth ODE) with ``solve_ivp`` (DOP853) and terminal, directional events, decides the
next mode from the state at the event, and restarts. Directional events matter: a restarted
mode begins on the surface it has just left (g = 0 at t0), and ``solve_ivp`` only reports a
crossing in the event's own direction, so the departure is never mistaken for an arrival.

Sign conventions (those of issue 8 and the agreed friction representation):
- A friction force F opposes the relative velocity v_rel: slip F = Fc sign(v_rel) + b v_rel
  acts on the body as -F. Stick (v_rel = 0 held) lasts while the force needed to hold it
  satisfies |F| <= Fs (static limit Fs >= Fc) and breaks away when it would exceed Fs.
- ``relay(x, on, off, high, low)``: the output becomes ``high`` once x rises above ``on``,
  ``low`` once x falls below ``off`` (off < on: hysteresis), and holds otherwise.
- Play operator (backlash of width w): the output y keeps |x - y| <= w/2 and changes only
  while the input pushes on one side of the gap (Krasnosel'skii and Pokrovskii, "Systems
  with Hysteresis", 1989; Brokate and Sprekels, "Hysteresis and Phase Transitions", 1996).

Derivations are in each function's docstring; tests/references/test_hybrid_references.py
checks every SciPy reference against its closed form (to 1e-8 or better).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

RTOL, ATOL = 1e-10, 1e-12


# --------------------------------------------------------------------------------------------
# The mode-switching driver shared by the SciPy references
# --------------------------------------------------------------------------------------------

@dataclass
class Segment:
    """One mode's stretch of a hybrid run: [t0, t1] with its dense solution."""

    t0: float
    t1: float
    mode: object
    sol: Callable


@dataclass
class HybridRun:
    """A hand-switched SciPy run: its segments and the log of mode changes.

    ``log`` holds (t, label, state before, state after) for every switch, in time order;
    ``nfev`` counts the right-hand-side calls of every segment; ``__call__(t)`` evaluates the
    states on a grid (shape (n_states, len(t))), a time on a boundary taking the earlier
    segment.
    """

    segments: list[Segment] = field(default_factory=list)
    log: list[tuple[float, str, np.ndarray]] = field(default_factory=list)
    nfev: int = 0

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ends = np.array([s.t1 for s in self.segments])
        lo, hi = self.segments[0].t0, ends[-1]
        if t.size and (t.min() < lo - 1e-12 * max(1.0, abs(lo))
                       or t.max() > hi + 1e-12 * max(1.0, abs(hi))):
            raise ValueError(f"times outside the run's span [{lo}, {hi}]")
        idx = np.minimum(np.searchsorted(ends, t, side="left"), len(ends) - 1)
        out = None
        for k in np.unique(idx):
            sel = idx == k
            vals = np.atleast_2d(self.segments[k].sol(np.clip(t[sel], self.segments[k].t0,
                                                                self.segments[k].t1)))
            if vals.shape[-1] != sel.sum():
                vals = vals.reshape(-1, sel.sum())
            if out is None:
                out = np.empty((vals.shape[0], t.size))
            out[:, sel] = vals
        return out

    def times(self, label: str) -> np.ndarray:
        """Times of the switches whose label starts with ``label``."""
        return np.array([entry[0] for entry in self.log if entry[1].startswith(label)])


def _ev(fn, direction: float):
    fn.terminal = True
    fn.direction = direction
    return fn


def run_modes(law, mode, y0, t_span, rtol: float = RTOL, atol: float = ATOL,
              max_switches: int = 100_000, max_step: float = math.inf) -> HybridRun:
    """Integrate a hybrid system mode by mode.

    ``law(mode)`` returns (rhs, events, jump[, options]): rhs(t, y) of the mode, a list of
    event functions (each terminal, with a direction), jump(k, t, y) -> (mode, y, label)
    saying what happens when event k fires, and optionally a dict of solve_ivp step options
    for the segment (first_step, max_step). The run restarts from the jump's state in the new mode,
    until t_span[1], or ends at the jump if its mode is None. Raises if a segment fails or
    more than ``max_switches`` switches occur (a Zeno run must be cut off by the caller's own
    jump logic, never silently). ``solve_ivp`` sees an event only as a sign change between
    step ends, so a mode whose own solution is trivial (steps grow without bound) but whose
    events depend on t explicitly needs ``max_step`` below the events' time scale.
    """
    t, t_end = map(float, t_span)
    y = np.asarray(y0, dtype=float)
    run = HybridRun()
    while True:
        rhs, events, jump, *extra = law(mode)
        step = {"max_step": max_step, **(extra[0] if extra else {})}
        sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=rtol, atol=atol,
                        events=events or None, dense_output=True, **step)
        if sol.status < 0:
            raise RuntimeError(f"reference integration failed in mode {mode!r} at t = {t}: "
                               f"{sol.message}")
        run.nfev += sol.nfev
        run.segments.append(Segment(t, float(sol.t[-1]), mode, sol.sol))
        if sol.status == 0:
            return run
        t = float(sol.t[-1])
        fired = [k for k, te in enumerate(sol.t_events) if te.size and te[-1] == t]
        before = sol.y[:, -1].copy()
        mode, y, label = jump(fired[0], t, before.copy())
        run.log.append((t, label, before, y.copy()))
        if len(run.log) > max_switches:
            raise RuntimeError(f"more than {max_switches} mode switches by t = {t}")
        if mode is None:
            return run
        if t >= t_end:
            run.segments.append(Segment(t, t, mode, lambda tt, yy=y: np.repeat(
                yy[:, None], np.size(tt), axis=1)))
            return run


def _sgn(v: float) -> float:
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def _check_friction(Fc: float, Fs: float) -> None:
    if not (Fc >= 0 and Fs >= Fc):
        raise ValueError(f"friction needs 0 <= Fc <= Fs, got Fc = {Fc}, Fs = {Fs}")


# --------------------------------------------------------------------------------------------
# a. Spring-mass with Coulomb friction released from rest
# --------------------------------------------------------------------------------------------

@dataclass
class CoulombOscillator:
    """Closed form of m x'' = -k x - Fc sign(x'), static limit Fs >= Fc, from rest at x0.

    With w = sqrt(k/m) and the turning points a_0 = x0, a_1, ...: while moving away from
    a_n (which needs |k a_n| > Fs), friction acts as the constant force +Fc sign(a_n) (it
    opposes the velocity, whose sign is -sign(a_n)), so the half cycle is the harmonic arc

        x(t) = c_n + (a_n - c_n) cos(w (t - t_n)),   c_n = sign(a_n) Fc / k,  t_n = n pi / w,

    ending after the half period pi/w at a_{n+1} = 2 c_n - a_n: the amplitude falls by
    2 Fc/k per half cycle and the side alternates (while |a_n| > 2 Fc/k). The mass sticks at
    the first turning point with |k a_N| <= Fs (v = 0 and the spring cannot overcome static
    friction) and stays there exactly: t_stick = N pi / w, x_stick = a_N.
    """

    m: float
    k: float
    Fc: float
    Fs: float
    x0: float
    turning: np.ndarray = field(init=False)  # a_0 .. a_N
    t_turning: np.ndarray = field(init=False)  # t_0 .. t_N

    def __post_init__(self):
        _check_friction(self.Fc, self.Fs)
        if self.Fc <= 0 and abs(self.k * self.x0) > self.Fs:
            raise ValueError("without kinetic friction (Fc = 0) the mass never sticks")
        a = [float(self.x0)]
        while abs(self.k * a[-1]) > self.Fs:
            a.append(2 * _sgn(a[-1]) * self.Fc / self.k - a[-1])
        self.turning = np.array(a)
        self.t_turning = np.arange(len(a)) * math.pi / self.omega

    @property
    def omega(self) -> float:
        return math.sqrt(self.k / self.m)

    @property
    def half_cycles(self) -> int:
        return len(self.turning) - 1

    @property
    def t_stick(self) -> float:
        return float(self.t_turning[-1])

    @property
    def x_stick(self) -> float:
        return float(self.turning[-1])

    def _half_cycle(self, t):
        """Per time: the turning point a it started from, the centre c = sign(a) Fc/k it
        oscillates about, the phase omega (t - t_turn), and whether it still moves."""
        t = np.asarray(t, dtype=float)
        n = np.minimum(np.floor(t * self.omega / math.pi).astype(int), self.half_cycles)
        a = self.turning[n]
        c = np.sign(a) * self.Fc / self.k
        return a, c, self.omega * (t - self.t_turning[n]), n < self.half_cycles

    def x(self, t) -> np.ndarray:
        """The closed-form position on any time grid t >= 0."""
        a, c, phase, moving = self._half_cycle(t)
        return np.where(moving, c + (a - c) * np.cos(phase), a)

    def v(self, t) -> np.ndarray:
        a, c, phase, moving = self._half_cycle(t)
        return np.where(moving, -(a - c) * self.omega * np.sin(phase), 0.0)


def coulomb_oscillator_reference(m, k, Fc, Fs, x0, v0, t_end, rtol=RTOL, atol=ATOL):
    """Event-driven SciPy run of m x'' = -k x - Fc sign(x') with stick (static limit Fs).

    Modes: ("slip", s) with s = sign(x') held: x'' = (-k x - Fc s)/m, leaving when x' = 0
    (event in the direction -s); ("stick",): x' = x'' = 0, kept while |k x| <= Fs (no other
    force acts, so a stuck mass stays stuck). At v = 0 the next mode is stick if |k x| <= Fs,
    else slip in the direction of the spring force, s = -sign(x). State (x, v).
    """
    _check_friction(Fc, Fs)

    def after_rest(t, y, label):
        if abs(k * y[0]) <= Fs:
            return ("stick",), np.array([y[0], 0.0]), f"stick{label}"
        return ("slip", -_sgn(y[0])), np.array([y[0], 0.0]), f"reverse{label}"

    def law(mode):
        if mode[0] == "stick":
            return (lambda t, y: [0.0, 0.0]), [], None
        s = mode[1]
        rest = _ev(lambda t, y: y[1], -s)
        return ((lambda t, y: [y[1], (-k * y[0] - Fc * s) / m]), [rest],
                lambda i, t, y: after_rest(t, y, ""))

    if v0 == 0:
        mode, _, _ = after_rest(0.0, np.array([x0, 0.0]), "")
    else:
        mode = ("slip", _sgn(v0))
    return run_modes(law, mode, [x0, v0], (0.0, t_end), rtol, atol)


# --------------------------------------------------------------------------------------------
# b. Mass on a moving belt: the stick-slip oscillator
# --------------------------------------------------------------------------------------------

@dataclass
class BeltLimitCycle:
    """Closed form of the stick-slip limit cycle of m x'' = -k x - F(x' - vb), belt speed
    vb > 0, F = Fc sign(v_rel) in slip (no viscous part), |F| <= Fs in stick.

    Stick (v = vb, x'' = 0): the friction holds the mass with F = -k x; the mass rides with
    the belt while |k x| <= Fs, so it breaks away at x_b = Fs/k (x grows at vb).
    Slip: the spring pulls back harder than static friction can hold, the mass slows,
    v_rel < 0, so F = -Fc acts on the body as +Fc (the belt drags it forward):
    m x'' = -k x + Fc, a harmonic arc about x_c = +Fc/k. With y = x - x_c,
    y(0) = y0 = (Fs - Fc)/k, y'(0) = vb, write y = A sin(w tau + theta), w = sqrt(k/m),
    A = sqrt(y0^2 + (vb/w)^2), theta = atan2(w y0, vb). The velocity A w cos(w tau + theta)
    first returns to vb at w tau + theta = 2 pi - theta, where y = -y0: the slip lasts
    T_slip = (2 pi - 2 theta)/w and ends at x_s = (2 Fc - Fs)/k with v_rel = 0. There
    |k x_s| <= Fs (as 0 <= Fc <= Fs), so it sticks again and rides to x_b:
    T_stick = (x_b - x_s)/vb = 2 (Fs - Fc)/(k vb).

    Period T = T_stick + T_slip, stick fraction T_stick / T. (With Fs = Fc the stick
    vanishes and the orbit is the harmonic one touching v = vb.) A start stuck anywhere in
    |k x0| <= Fs joins the cycle at its first break-away, (x_b - x0)/vb later.
    """

    m: float
    k: float
    Fc: float
    Fs: float
    vb: float

    def __post_init__(self):
        _check_friction(self.Fc, self.Fs)
        if not self.vb > 0:
            raise ValueError(f"the closed form takes a belt speed vb > 0, got {self.vb}")

    @property
    def omega(self) -> float:
        return math.sqrt(self.k / self.m)

    @property
    def x_break(self) -> float:
        return self.Fs / self.k

    @property
    def x_stick(self) -> float:
        return (2 * self.Fc - self.Fs) / self.k

    @property
    def theta(self) -> float:
        return math.atan2(self.omega * (self.Fs - self.Fc) / self.k, self.vb)

    @property
    def amplitude(self) -> float:
        """Amplitude of the slip arc about Fc/k."""
        return math.hypot((self.Fs - self.Fc) / self.k, self.vb / self.omega)

    @property
    def t_stick(self) -> float:
        return 2 * (self.Fs - self.Fc) / (self.k * self.vb)

    @property
    def t_slip(self) -> float:
        return (2 * math.pi - 2 * self.theta) / self.omega

    @property
    def period(self) -> float:
        return self.t_stick + self.t_slip

    @property
    def stick_fraction(self) -> float:
        return self.t_stick / self.period

    def _phase(self, t, x0):
        if abs(self.k * x0) > self.Fs:
            raise ValueError(f"x0 = {x0} is outside the stick band |x| <= Fs/k = "
                             f"{self.Fs / self.k}: a stuck start needs it inside")
        t = np.asarray(t, dtype=float)
        t_first = (self.x_break - x0) / self.vb
        tau = np.mod(t - t_first, self.period)  # time since the last break-away
        return t, t_first, tau

    def x(self, t, x0: float = 0.0) -> np.ndarray:
        """Closed-form position on any grid, starting stuck (v = vb) at x0 at t = 0."""
        t, t_first, tau = self._phase(t, x0)
        w, A, th = self.omega, self.amplitude, self.theta
        slip = self.Fc / self.k + A * np.sin(w * tau + th)
        stick = self.x_stick + self.vb * (tau - self.t_slip)
        cyc = np.where(tau < self.t_slip, slip, stick)
        return np.where(t < t_first, x0 + self.vb * t, cyc)

    def v(self, t, x0: float = 0.0) -> np.ndarray:
        t, t_first, tau = self._phase(t, x0)
        w, A, th = self.omega, self.amplitude, self.theta
        cyc = np.where(tau < self.t_slip, A * w * np.cos(w * tau + th), self.vb)
        return np.where(t < t_first, self.vb, cyc)


def belt_reference(m, k, Fc, Fs, vb, x0, v0, t_end, b: float = 0.0, rtol=RTOL, atol=ATOL):
    """Event-driven SciPy run of the belt oscillator m x'' = -k x - F(v_rel), v_rel = x' - vb,
    slip F = Fc sign(v_rel) + b v_rel, stick |F| <= Fs. State (x, v).

    Stick mode: x' = vb exactly, x'' = 0; the holding force is F = -k x (b v_rel = 0), so it
    leaves when |k x| reaches Fs (events k x = +-Fs), into slip with s = sign(v_rel) =
    -sign(x) (the spring wins; Fs >= Fc makes that direction consistent). Slip mode
    ("slip", s): x'' = (-k x - Fc s - b (x' - vb))/m, until v_rel crosses 0 (direction -s);
    there it sticks if |k x| <= Fs, else slips on the other side, s = -sign(x).
    Log labels: "stick" (stick begins), "break" (break-away), "reverse" (slip through).
    Fs = Fc (with b = 0) is refused: the stick phase vanishes and the slip arc touches
    v_rel = 0 tangentially, which events cannot decide (use BeltLimitCycle). Without
    viscous damping a slip start whose arc about Fc/k never reaches v = vb (amplitude times
    sqrt(k/m) below vb) slips forever: the other periodic orbits of the undamped system.
    """
    _check_friction(Fc, Fs)
    if Fs == Fc and b == 0:
        raise ValueError("belt_reference needs Fs > Fc (or viscous b > 0): with Fs = Fc the "
                         "orbit touches v_rel = 0 tangentially; BeltLimitCycle covers it")

    def at_rel_rest(t, y):
        if abs(k * y[0]) <= Fs:
            return ("stick",), np.array([y[0], vb]), "stick"
        return ("slip", -_sgn(y[0])), np.array([y[0], vb]), "reverse"

    def law(mode):
        if mode[0] == "stick":
            up = _ev(lambda t, y: k * y[0] - Fs, 1.0)
            down = _ev(lambda t, y: k * y[0] + Fs, -1.0)
            return ((lambda t, y: [vb, 0.0]), [up, down],
                    lambda i, t, y: (("slip", -_sgn(y[0])), np.array([y[0], vb]), "break"))
        s = mode[1]
        rest = _ev(lambda t, y: y[1] - vb, -s)
        return ((lambda t, y: [y[1], (-k * y[0] - Fc * s - b * (y[1] - vb)) / m]), [rest],
                lambda i, t, y: at_rel_rest(t, y))

    if v0 == vb:
        mode = ("stick",) if abs(k * x0) <= Fs else ("slip", -_sgn(x0))
    else:
        mode = ("slip", _sgn(v0 - vb))
    return run_modes(law, mode, [x0, v0], (0.0, t_end), rtol, atol)


def cycle_statistics(stick_starts, stick_ends) -> tuple[float, float, int]:
    """Mean period and stick fraction from stick-begin and break-away times.

    The period is the mean spacing of the stick starts; the stick fraction is the stuck time
    of the whole cycles between the first and the last stick start over their duration.
    Returns (period, stick_fraction, cycles counted).
    """
    s = np.asarray(stick_starts, dtype=float)
    e = np.asarray(stick_ends, dtype=float)
    if s.size < 2:
        raise ValueError("fewer than two stick phases: no whole cycle to measure")
    span = s[-1] - s[0]
    ends = e[(e > s[0]) & (e <= s[-1])]
    starts = s[:-1]
    if ends.size != starts.size:
        raise ValueError(f"{starts.size} stick phases but {ends.size} break-aways between "
                         "the first and last stick start: the cycle is not stick-slip")
    return span / (s.size - 1), float(np.sum(ends - starts)) / span, s.size - 1


# --------------------------------------------------------------------------------------------
# c. Block under a ramp force
# --------------------------------------------------------------------------------------------

@dataclass
class RampBreakaway:
    """Closed form of m x'' = c t - F(x'), c > 0, starting at rest at x0 at t = 0.

    The holding force needed while stuck is F = c t; it stays at or below Fs until
    t_b = Fs / c, so x = x0 exactly on [0, t_b]. Then v > 0 (v' = (c t - Fc)/m > 0 for
    t > t_b, as c t_b = Fs >= Fc), so F = Fc and
        v = (c (t^2 - t_b^2)/2 - Fc (t - t_b)) / m,
        x = x0 + (c (t^3 - t_b^3)/6 - c t_b^2 (t - t_b)/2 - Fc (t - t_b)^2 / 2) / m.
    """

    m: float
    c: float
    Fc: float
    Fs: float
    x0: float = 0.0

    def __post_init__(self):
        _check_friction(self.Fc, self.Fs)
        if not self.c > 0:
            raise ValueError(f"the ramp rate c must be positive, got {self.c}")

    @property
    def t_break(self) -> float:
        return self.Fs / self.c

    def x(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        tb, c = self.t_break, self.c
        d = np.maximum(t - tb, 0.0)
        tt = tb + d
        return self.x0 + (c * (tt**3 - tb**3) / 6 - c * tb**2 * d / 2
                          - self.Fc * d**2 / 2) / self.m

    def v(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        tb = self.t_break
        d = np.maximum(t - tb, 0.0)
        return (self.c * ((tb + d)**2 - tb**2) / 2 - self.Fc * d) / self.m


def ramp_reference(m, c, Fc, Fs, x0, t_end, rtol=RTOL, atol=ATOL):
    """Event-driven SciPy run of m x'' = c t - F(x'): stick while |c t| <= Fs (events
    c t = +-Fs), slip with F = Fc sign(v) until v = 0 (then stick if |c t| <= Fs)."""
    _check_friction(Fc, Fs)

    def law(mode):
        if mode[0] == "stick":
            up = _ev(lambda t, y: c * t - Fs, 1.0)
            down = _ev(lambda t, y: c * t + Fs, -1.0)
            return ((lambda t, y: [0.0, 0.0]), [up, down],
                    lambda i, t, y: (("slip", _sgn(c * t)), y, "break"))
        s = mode[1]
        rest = _ev(lambda t, y: y[1], -s)

        def jump(i, t, y):
            if abs(c * t) <= Fs:
                return ("stick",), np.array([y[0], 0.0]), "stick"
            return ("slip", _sgn(c * t)), np.array([y[0], 0.0]), "reverse"

        return (lambda t, y: [y[1], (c * t - Fc * s) / m]), [rest], jump

    return run_modes(law, ("stick",), [x0, 0.0], (0.0, t_end), rtol, atol)


# --------------------------------------------------------------------------------------------
# d. Relay feedback: hysteresis on an integrator; sliding on a first-order lag
# --------------------------------------------------------------------------------------------

@dataclass
class RelayIntegrator:
    """Closed form of x' = -D relay(x), D > 0, relay with on > off, high > 0 > low.

    With u = high, x falls at D high until it drops below ``off`` (u -> low); with u = low it
    rises at D |low| until it exceeds ``on`` (u -> high). The limit cycle is a triangle wave
    between off and on (peak to peak on - off; amplitude h for thresholds +-h), with legs
    (on - off)/(D high) falling and (on - off)/(D |low|) rising:
        T = (on - off)/D (1/high + 1/|low|)  (= 4 h / D for +-h and levels +-1).
    x0 must be consistent with the relay's state u0: u0 = high needs x0 >= off (else it
    would already have switched), u0 = low needs x0 <= on.
    """

    D: float
    on: float
    off: float
    high: float = 1.0
    low: float = -1.0
    x0: float = 0.0
    u0: float = 1.0

    def __post_init__(self):
        if not (self.D > 0 and self.on > self.off and self.high > 0 > self.low):
            raise ValueError("need D > 0, on > off and high > 0 > low")
        if self.u0 not in (self.high, self.low):
            raise ValueError(f"u0 = {self.u0} is neither high nor low")
        if (self.u0 == self.high and self.x0 < self.off) or (self.u0 == self.low
                                                              and self.x0 > self.on):
            raise ValueError(f"x0 = {self.x0} contradicts the relay's state u0 = {self.u0}")

    @property
    def period(self) -> float:
        return (self.on - self.off) / self.D * (1 / self.high + 1 / -self.low)

    def switch_times(self, t_end: float) -> np.ndarray:
        """Times of the relay's switches in (0, t_end]."""
        fall, rise = ((self.on - self.off) / (self.D * self.high),
                      (self.on - self.off) / (self.D * -self.low))
        if self.u0 == self.high:
            first, legs = (self.x0 - self.off) / (self.D * self.high), (rise, fall)
        else:
            first, legs = (self.on - self.x0) / (self.D * -self.low), (fall, rise)
        out, tt, k = [], first, 0
        while tt <= t_end:
            out.append(tt)
            tt += legs[k % 2]
            k += 1
        return np.array(out)

    def x(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        sw = self.switch_times(float(np.max(t)) if t.size else 0.0)
        n = np.searchsorted(sw, t, side="left")  # switches strictly before t
        starts = np.concatenate([[0.0], sw])[n]
        other = self.low if self.u0 == self.high else self.high
        u = np.where(n % 2 == 0, self.u0, other)
        x_start = np.where(n == 0, self.x0, np.where(u == self.high, self.on, self.off))
        return x_start - self.D * u * (t - starts)


def relay_integrator_reference(D, on, off, high, low, x0, u0, t_end, rtol=RTOL, atol=ATOL):
    """Event-driven SciPy run of x' = -D u, u the relay's held output (see RelayIntegrator)."""

    def law(u):
        if u == high:
            ev = _ev(lambda t, y: y[0] - off, -1.0)
            return (lambda t, y: [-D * high]), [ev], lambda i, t, y: (low, y, "low")
        ev = _ev(lambda t, y: y[0] - on, 1.0)
        return (lambda t, y: [-D * low]), [ev], lambda i, t, y: (high, y, "high")

    return run_modes(law, u0, [x0], (0.0, t_end), rtol, atol)


@dataclass
class RelayLag:
    """Closed form of tau x' = -x + u, u = sign(r - x), |r| < 1 (relay feedback on a lag).

    From x0 < r, u = +1 and x = 1 + (x0 - 1) e^(-t/tau) reaches r at
    t_r = tau ln((1 - x0)/(1 - r)); from x0 > r, u = -1, x = -1 + (x0 + 1) e^(-t/tau),
    t_r = tau ln((1 + x0)/(1 + r)). On x = r both sides point at the surface
    ((1 - r)/tau > 0 below, (-1 - r)/tau < 0 above), so the solution slides (Filippov):
    x = r for all t >= t_r with the equivalent control u_eq = r (from 0 = -r + u_eq).
    """

    tau: float
    r: float
    x0: float

    def __post_init__(self):
        if not (self.tau > 0 and -1 < self.r < 1):
            raise ValueError("need tau > 0 and -1 < r < 1")

    @property
    def t_reach(self) -> float:
        if self.x0 == self.r:
            return 0.0
        s = 1.0 if self.x0 < self.r else -1.0
        return self.tau * math.log((s - self.x0) / (s - self.r))

    @property
    def u_eq(self) -> float:
        return self.r

    def x(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        s = 1.0 if self.x0 < self.r else -1.0
        return np.where(t < self.t_reach, s + (self.x0 - s) * np.exp(-t / self.tau), self.r)

    def u(self, t) -> np.ndarray:
        """The control: +-1 before the surface, u_eq = r while sliding."""
        t = np.asarray(t, dtype=float)
        s = 1.0 if self.x0 < self.r else -1.0
        return np.where(t < self.t_reach, s, self.r)


def relay_lag_reference(tau, r, x0, t_end, rtol=RTOL, atol=ATOL):
    """Event-driven SciPy run of tau x' = -x + sign(r - x) with a Filippov sliding mode.

    Modes +1 / -1 (u held) until x = r; there the field on each side is evaluated, and if
    both point at the surface the mode becomes "slide" with the equivalent control that keeps
    x' = 0 (u_eq = x = r, inside [-1, 1]); otherwise it crosses. Raises if neither applies.
    """

    def at_surface(t, y):
        below, above = (1 - y[0]) / tau, (-1 - y[0]) / tau
        if below > 0 > above:
            return "slide", np.array([r]), "slide"
        raise RuntimeError(f"x = r = {r} is not attractive from both sides: {below}, {above}")

    def law(mode):
        if mode == "slide":
            return (lambda t, y: [0.0]), [], None
        u = mode
        ev = _ev(lambda t, y: y[0] - r, u)
        return (lambda t, y: [(-y[0] + u) / tau]), [ev], lambda i, t, y: at_surface(t, y)

    mode = "slide" if x0 == r else (1.0 if x0 < r else -1.0)
    return run_modes(law, mode, [x0], (0.0, t_end), rtol, atol)


# --------------------------------------------------------------------------------------------
# e. Bouncing ball
# --------------------------------------------------------------------------------------------

@dataclass
class BouncingBall:
    """Closed form of a ball dropped from rest at height h onto a floor, restitution e < 1.

    First impact at t1 = sqrt(2 h / g) with speed g t1; after impact n the ball leaves at
    e^n g t1 and flies 2 e^n t1. Impact times T_n = t1 + 2 t1 (e + ... + e^(n-1)) =
    t1 + 2 t1 e (1 - e^(n-1))/(1 - e), accumulating at t_inf = t1 (1 + e)/(1 - e)
    (infinitely many impacts, a Zeno point); the ball rests on the floor afterwards.
    """

    h: float
    e: float
    g: float = 9.81

    def __post_init__(self):
        if not (self.h > 0 and 0 <= self.e < 1 and self.g > 0):
            raise ValueError("need h > 0, 0 <= e < 1, g > 0")

    @property
    def t1(self) -> float:
        return math.sqrt(2 * self.h / self.g)

    @property
    def t_rest(self) -> float:
        return self.t1 * (1 + self.e) / (1 - self.e)

    def impact_times(self, n: int) -> np.ndarray:
        """The first n impact times T_1 .. T_n."""
        j = np.arange(1, n + 1)
        return self.t1 + 2 * self.t1 * self.e * (1 - self.e ** (j - 1)) / (1 - self.e)

    def _flight(self, t):
        """(time since the last impact or the drop, launch speed, impacts so far) on t.

        Impacts are listed until the flights fall below 1e-17 t1 (beyond double precision
        of the times); the few left before t_rest change z by far less than round-off."""
        n_max = 1 if self.e == 0 else int(math.ceil(math.log(1e-17) / math.log(self.e))) + 1
        T = self.impact_times(n_max)
        n = np.searchsorted(T, t, side="right")  # impacts at or before t
        Tn = np.concatenate([[0.0], T])[n]
        v0 = np.where(n == 0, 0.0, self.g * self.t1 * self.e ** n)
        return t - Tn, v0, n

    def x(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        s, v0, n = self._flight(np.minimum(t, self.t_rest))
        z = np.where(n == 0, self.h - self.g * s**2 / 2, v0 * s - self.g * s**2 / 2)
        return np.where(t >= self.t_rest, 0.0, np.maximum(z, 0.0))

    def v(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        s, v0, n = self._flight(np.minimum(t, self.t_rest))
        return np.where(t >= self.t_rest, 0.0, v0 - self.g * s)


def bouncing_ball_reference(h, e, g, n_impacts, rtol=RTOL, atol=ATOL):
    """Event-driven SciPy run of z'' = -g, impact at z = 0 (falling) with v -> -e v, stopped
    at the ``n_impacts``-th impact (the Zeno tail is the closed form's business). State
    (z, v); log label "impact", with the states before and after each impact."""
    count = [0]

    def jump(i, t, y):
        count[0] += 1
        return (None if count[0] >= n_impacts else "fly"), np.array([0.0, -e * y[1]]), "impact"

    def law(mode):
        return (lambda t, y: [y[1], -g]), [_ev(lambda t, y: y[0], -1.0)], jump

    # every impact comes before the accumulation time, so this span is long enough
    t_end = 2 * math.sqrt(2 * h / g) * (1 + e) / (1 - e)
    return run_modes(law, "fly", [h, 0.0], (0.0, t_end), rtol, atol)


# --------------------------------------------------------------------------------------------
# f. The play operator (backlash of width w)
# --------------------------------------------------------------------------------------------

def play_discrete(x, w: float, y0: float) -> np.ndarray:
    """The play operator at sample points: y_k = min(max(y_(k-1), x_k - w/2), x_k + w/2).

    Exact at the samples when the input is monotone between consecutive samples (the play
    operator's rate independence; Krasnosel'skii and Pokrovskii 1989, section 2.2).
    """
    x = np.asarray(x, dtype=float)
    if abs(x[0] - y0) > w / 2:
        raise ValueError(f"y0 = {y0} is more than w/2 = {w / 2} from the input {x[0]}")
    y = np.empty_like(x)
    prev = y0
    for k, xk in enumerate(x):
        prev = min(max(prev, xk - w / 2), xk + w / 2)
        y[k] = prev
    return y


def play_sine(t, A: float, omega: float, w: float, y0: float = 0.0,
              phase: float = 0.0) -> np.ndarray:
    """Closed form of the play operator of width w on x(t) = A sin(omega t + phase), t >= 0.

    Between consecutive extrema of the input (omega t + phase = pi/2 + j pi) the input is
    monotone, and the play operator's output is y = max(y_j, x - w/2) on a rising stretch
    and y = min(y_j, x + w/2) on a falling one, y_j being the output at the stretch's start
    (y0 at t = 0, |x(0) - y0| <= w/2). For A > w/2 every stretch after the first starts at
    +-(A - w/2): the output follows x at a distance w/2 once the gap is taken up, holds at
    the top A - w/2 until x has fallen by w, and so on.
    """
    t = np.asarray(t, dtype=float)
    if not (omega > 0 and w >= 0 and A >= 0):
        raise ValueError("need omega > 0, w >= 0 and A >= 0")
    if np.any(t < 0):
        raise ValueError("the closed form starts at t = 0")
    x0 = A * math.sin(phase)
    if abs(x0 - y0) > w / 2:
        raise ValueError(f"y0 = {y0} is more than w/2 = {w / 2} from the input {x0}")
    t_max = float(np.max(t)) if t.size else 0.0
    j0 = math.floor((phase - math.pi / 2) / math.pi) + 1  # first extremum at or after t = 0
    j1 = max(j0, math.floor((omega * t_max + phase - math.pi / 2) / math.pi)) + 1
    ext = (math.pi / 2 + np.arange(j0, j1 + 1) * math.pi - phase) / omega
    bounds = np.concatenate([[0.0], ext[ext > 0]])
    starts = [y0]
    for a, b in zip(bounds[:-1], bounds[1:]):
        rising = math.cos(omega * (a + b) / 2 + phase) > 0
        xb = A * math.sin(omega * b + phase)
        starts.append(max(starts[-1], xb - w / 2) if rising else min(starts[-1], xb + w / 2))
    idx = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(bounds) - 1)
    mid = (bounds[idx] + np.append(bounds[1:], bounds[-1] + math.pi / omega)[idx]) / 2
    rising = np.cos(omega * mid + phase) > 0
    x = A * np.sin(omega * t + phase)
    ys = np.array(starts)[idx]
    return np.where(rising, np.maximum(ys, x - w / 2), np.minimum(ys, x + w / 2))


def play_reference(A, omega, w, y0, t_end, phase=0.0, rtol=RTOL, atol=ATOL):
    """Event-driven SciPy run of the play operator on x = A sin(omega t + phase). State y.

    Modes: "held" (y' = 0) until x - y reaches +w/2 rising (-> "up") or -w/2 falling
    (-> "down"); "up"/"down" (y' = x'(t), the output dragged along) until x' changes sign
    (-> "held"). Steps are capped at 1/200 of the input's period, as the held mode's
    events depend on t alone: a gap closed and reopened within one step (a graze deeper than
    A (1 - cos(pi/100)) ~ 5e-4 A) would go unseen.
    """
    def x(t):
        return A * math.sin(omega * t + phase)

    def xd(t):
        return A * omega * math.cos(omega * t + phase)

    def law(mode):
        if mode == "held":
            up = _ev(lambda t, y: x(t) - y[0] - w / 2, 1.0)
            down = _ev(lambda t, y: x(t) - y[0] + w / 2, -1.0)
            return ((lambda t, y: [0.0]), [up, down],
                    lambda i, t, y: (("up", "down")[i], y, ("up", "down")[i]))
        turn = _ev(lambda t, y: xd(t), -1.0 if mode == "up" else 1.0)
        return (lambda t, y: [xd(t)]), [turn], lambda i, t, y: ("held", y, "held")

    d = x(0.0) - y0
    mode = ("up" if d >= w / 2 and xd(0.0) > 0 else
            "down" if d <= -w / 2 and xd(0.0) < 0 else "held")
    return run_modes(law, mode, [y0], (0.0, t_end), rtol, atol,
                     max_step=2 * math.pi / omega / 200)


# --------------------------------------------------------------------------------------------
# g. Impact of two inertias across a backlash gap
# --------------------------------------------------------------------------------------------

def backlash_impact(J1: float, J2: float, w1: float, w2: float, e: float,
                    ratio: float = 1.0) -> tuple[float, float, float]:
    """Velocities after an impact of two inertias at a gear tooth, and the energy it loses.

    The contact closes the gap in u = w1 - N w2 (N = ``ratio``; N = 1 for two bodies on
    one line). Newton's restitution law u+ = -e u- with an impulse P at the contact,
    J1 dw1 = -P and J2 dw2 = N P (the tooth's lever), gives P = (1 + e) mu u- with the
    reduced inertia mu = 1 / (1/J1 + N^2/J2). It conserves J1 w1 + J2 w2 / N (the
    impulses cancel in it) and loses
        dE = (1 - e^2) mu u-^2 / 2
    of kinetic energy (none for e = 1; Brogliato, "Nonsmooth Mechanics", 3rd ed., 4.1).
    Returns (w1+, w2+, dE).
    """
    if not (J1 > 0 and J2 > 0 and 0 <= e <= 1 and ratio != 0):
        raise ValueError("need J1, J2 > 0, 0 <= e <= 1 and a nonzero ratio")
    mu = 1.0 / (1.0 / J1 + ratio**2 / J2)
    u = w1 - ratio * w2
    P = (1 + e) * mu * u
    return w1 - P / J1, w2 + ratio * P / J2, 0.5 * (1 - e**2) * mu * u**2


def gear_backlash_reference(J1, J2, N, gap, e, T0, Omega, k2, theta0, t_end,
                            u_lock: float = 1e-7, rtol=RTOL, atol=ATOL):
    """Event-driven SciPy run of two inertias coupled through a backlash gap, driven by
    T(t) = T0 sin(Omega t) on J1, the load J2 held by a spring k2 to ground.

    State (th1, th2, w1, w2, W), W = int T w1 dt the drive's work. The gap variable is
    delta = th1 - N th2 in [-gap/2, gap/2]. Modes:
    - "free": J1 w1' = T, J2 w2' = -k2 th2, until delta reaches +-gap/2 (from inside);
    - ("contact", s), teeth in contact on side s (delta = s gap/2 held): the contact force
      P (J1 w1' = T - P, J2 w2' = -k2 th2 + N P) keeps delta'' = 0,
      P = (J2 T + N J1 k2 th2) / (J2 + N^2 J1), and the contact lasts while s P > 0.
    At delta = s gap/2 an impact applies backlash_impact (Newton's law, restitution e). A
    Zeno sequence of bounces (e < 1 with the teeth pressed together) is cut when the impact
    speed |u| falls below ``u_lock``: a plastic impact (losing mu u^2 / 2 < mu u_lock^2 / 2,
    what the remaining bounces would add up to) then enters the contact mode. Energy ledger:
    E = (J1 w1^2 + J2 w2^2 + k2 th2^2)/2 obeys E(t) - E(0) = W(t) - (sum of impact losses),
    the losses in ``run.losses`` (t, dE). Log labels "impact", "lock", "release".
    """
    if not abs(theta0[0] - N * theta0[1]) < gap / 2:
        raise ValueError("the initial gap variable th1 - N th2 must lie inside (-gap/2, "
                         "gap/2)")
    losses = []

    def torque(t):
        return T0 * math.sin(Omega * t)

    def push(t, y):
        return (J2 * torque(t) + N * J1 * k2 * y[1]) / (J2 + N**2 * J1)

    def impact(side, t, y):
        u = y[2] - N * y[3]
        if not side * u > 0:
            raise RuntimeError(f"t = {t}: the teeth reached side {side:+d} of the gap with "
                               f"u = {u}, not approaching: an event of a flight's start")
        pressed = side * push(t, y) > 0
        ee = 0.0 if abs(u) < u_lock and pressed else e
        w1, w2, lost = backlash_impact(J1, J2, y[2], y[3], ee, N)
        losses.append((t, lost))
        y = np.array([y[0], y[1], w1, w2, y[4]])
        if ee == 0.0 and pressed:
            y[0] = N * y[1] + side * gap / 2  # on the surface exactly (an event's round-off)
            return ("contact", side), y, "lock"
        return "free", y, "impact"

    def law(mode):
        if mode == "free":
            hi = _ev(lambda t, y: y[0] - N * y[1] - gap / 2, 1.0)
            lo = _ev(lambda t, y: y[0] - N * y[1] + gap / 2, -1.0)
            # a flight after a bounce of speed u lasts about 2 u / (relative acceleration):
            # start with steps well inside it, so that its end is not stepped over
            return ((lambda t, y: [y[2], y[3], torque(t) / J1, -k2 * y[1] / J2,
                                   torque(t) * y[2]]),
                    [hi, lo], lambda i, t, y: impact((1, -1)[i], t, y),
                    {"first_step": max(u_lock, 1e-12) * 1e-2})
        side = mode[1]
        release = _ev(lambda t, y: push(t, y), -float(side))

        def rhs(t, y):
            P = push(t, y)
            return [y[2], y[3], (torque(t) - P) / J1, (-k2 * y[1] + N * P) / J2,
                    torque(t) * y[2]]

        return rhs, [release], lambda i, t, y: ("free", y, "release")

    th1, th2 = theta0[0], theta0[1]
    w1, w2 = (theta0[2], theta0[3]) if len(theta0) > 2 else (0.0, 0.0)
    run = run_modes(law, "free", [th1, th2, w1, w2, 0.0], (0.0, t_end), rtol, atol)
    run.losses = losses
    return run


def gear_energy(J1, J2, k2, y) -> np.ndarray:
    """Stored energy (J1 w1^2 + J2 w2^2 + k2 th2^2)/2 of gear_backlash_reference's states."""
    y = np.asarray(y, dtype=float)
    return (J1 * y[2] ** 2 + J2 * y[3] ** 2 + k2 * y[1] ** 2) / 2
