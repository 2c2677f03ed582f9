"""Describing functions of relay, memoryless and backlash nonlinearities, and the limit
cycles they predict for a loop with a linear part (harmonic balance).

**Describing function.** A nonlinearity n driven by the sinusoid x(theta) = A sin(theta),
theta = omega t, settles to a periodic output y(theta) (for the relays: the steady state of
their memory). Its first Fourier harmonic is y1 = b1 sin(theta) + a1 cos(theta) with

    b1 = (1/pi) int_0^{2 pi} y sin(theta) d theta,   a1 = (1/pi) int_0^{2 pi} y cos(theta) d theta,

and the describing function is the complex gain of that harmonic, N(A) = (b1 + j a1) / A
(phasor of y1 over phasor of x; a relay with hysteresis switches late, so a1 < 0 and N lags).
N does not depend on omega for these static and relay elements. References: A. Gelb and
W. E. Vander Velde, *Multiple-Input Describing Functions and Nonlinear System Design*
(McGraw-Hill, 1968), ch. 2 and the table of sinusoidal-input describing functions in its
appendix; J.-J. E. Slotine and W. Li, *Applied Nonlinear Control* (Prentice Hall, 1991),
ch. 5; D. P. Atherton, *Nonlinear Control Engineering* (Van Nostrand Reinhold, 1975), ch. 5-6.
Each class of :mod:`dynsim.analysis.nonlinearities` derives its formula from the switching
or break angles of the sine.

**Harmonic balance** (:mod:`dynsim.analysis.harmonic_balance`, where the method, Loeb's
criterion for the stability of a cycle and the accuracy seen against simulations are
described): for the loop y = G(s) u, u = -n(y), a limit cycle y ~ A sin(omega t) is
predicted where G(j omega) N(A) = -1, the Nyquist locus of G meets the critical locus
-1/N(A).
"""

from __future__ import annotations

from .harmonic_balance import LimitCycle, LimitCycles, limit_cycles
from .nonlinearities import (
    Backlash,
    CoulombFriction,
    DeadZone,
    DeadZoneRelay,
    Nonlinearity,
    Quantizer,
    Relay,
    Saturation,
    _nonlinearity,
)

__all__ = ["describing_function", "limit_cycles", "Nonlinearity", "Relay", "DeadZoneRelay",
           "Saturation", "DeadZone", "CoulombFriction", "Quantizer", "Backlash", "LimitCycle",
           "LimitCycles"]


def describing_function(kind, A, **params):
    """The sinusoidal-input describing function N(A) of a nonlinearity (see the module
    docstring for the definition, N = (b1 + j a1)/A for the input A sin(omega t)).

    ``kind`` is a name with its parameters as keywords, or a :class:`Nonlinearity`:

    - ``"relay"``: ``D`` (output +-D) and ``hysteresis`` h (switch at +-h), or the
      ``ds.relay`` form ``high``, ``low``, ``on``, ``off``;
    - ``"relay_dead_zone"``: ``D``, ``on`` (dead-zone half width), ``off`` (<= on, hysteresis);
    - ``"saturation"``: ``limit`` (|y| <= limit), ``slope`` (default 1);
    - ``"dead_zone"``: ``delta`` (y = 0 for |x| <= delta), ``slope`` (default 1);
    - ``"coulomb_friction"``: ``Fc``, ``viscous`` (A is then a velocity amplitude);
    - ``"quantizer"``: ``step``;
    - ``"backlash"``: ``width`` (total play; the output follows x at width/2), ``slope``.

    Returns a complex number for a scalar A, a complex array for an array of amplitudes.
    Example: ``describing_function("relay", 2.0, D=1)`` is 4/(2 pi).
    """
    return _nonlinearity(kind, params).N(A)
