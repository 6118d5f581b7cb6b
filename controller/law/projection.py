"""Projection operator for adaptive laws (Lavretsky & Gibson, arXiv:1112.4232; paper (35)).

Boundary function of a convex set with tolerance ε ∈ (0, 1]:
    ball:   f(θ) = ((1+ε)‖θ − c‖² − r²) / (ε r²),   ∇f = 2(1+ε)(θ − c)/(ε r²)
    box:    per component, f_i(θ_i) = ((1+ε)(θ_i − c_i)² − r_i²) / (ε r_i²)
f = 0 on the inner set Ω₀ (no modification inside), f = 1 on the hard bound Ω₁.

    Proj(θ, y) = y − (∇f ∇fᵀ / ‖∇f‖²) y f(θ)   if f(θ) > 0 and yᵀ∇f > 0,   else y.

Here ``y`` is the update direction itself (θ̇ = Proj(θ, y)): the outward normal part of y is
removed progressively across the annulus Ω₁ \\ Ω₀. Property (used by the Lyapunov proof):
(θ − θ*)ᵀ (Proj(θ, y) − y) <= 0 for every θ* in Ω₀. Because a discrete Euler step can still
cross Ω₁, ``euler_box`` / ``euler_ball`` clip the result back onto the set: the estimate
never leaves it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple


class BoxTerms(NamedTuple):
    """The constants of the box form for [lo, hi] and ε: centre c, 1 + ε, r², ε r² (r the
    half width), so that f(θ) = ((1 + ε)(θ − c)² − r²) / (ε r²)."""

    c: float
    one_eps: float
    r2: float
    eps_r2: float


def box_terms(lo: float, hi: float, eps: float) -> BoxTerms:
    """``BoxTerms`` of [lo, hi] with tolerance ε (computed once per gain change)."""
    r = 0.5 * (hi - lo)
    return BoxTerms(0.5 * (lo + hi), 1.0 + eps, r * r, eps * r * r)


def proj_box(theta: float, y: float, b: BoxTerms) -> float:
    """Projected rate of one parameter in the box of ``b`` (``box_terms``)."""
    d = theta - b.c
    f = (b.one_eps * d * d - b.r2) / b.eps_r2
    if f > 0.0 and y * d > 0.0:
        return y * (1.0 - f) if f < 1.0 else 0.0
    return y


def proj_scalar(theta: float, y: float, lo: float, hi: float, eps: float) -> float:
    """Projected rate of one parameter bounded to [lo, hi] (box form, one component)."""
    return proj_box(theta, y, box_terms(lo, hi, eps))


def euler_box(theta: float, y: float, dt: float, lo: float, hi: float, eps: float) -> float:
    """θ + dt·Proj(θ, y), clipped to [lo, hi]."""
    t = theta + dt * proj_scalar(theta, y, lo, hi, eps)
    return lo if t < lo else hi if t > hi else t


def proj_ball(theta: Sequence[float], y: Sequence[float], center: Sequence[float],
              radius: float, eps: float) -> tuple[float, ...]:
    """Projected rate for θ bounded to the ball ‖θ − c‖ <= radius (vector form)."""
    d = [t - c for t, c in zip(theta, center)]
    d2 = sum(v * v for v in d)
    r2 = radius * radius
    f = ((1.0 + eps) * d2 - r2) / (eps * r2)
    yd = sum(a * b for a, b in zip(y, d))
    if f > 0.0 and yd > 0.0 and d2 > 0.0:
        g = min(f, 1.0) * yd / d2  # ∇f ∝ d: (∇f∇fᵀ/‖∇f‖²) y = d (dᵀy)/‖d‖²
        return tuple(a - g * b for a, b in zip(y, d))
    return tuple(float(a) for a in y)


def euler_ball(theta: Sequence[float], y: Sequence[float], dt: float,
               center: Sequence[float], radius: float, eps: float) -> tuple[float, ...]:
    """θ + dt·Proj(θ, y), pulled radially back onto the ball if the step crossed it."""
    p = proj_ball(theta, y, center, radius, eps)
    t = [a + dt * b for a, b in zip(theta, p)]
    d = [a - c for a, c in zip(t, center)]
    n = math.sqrt(sum(v * v for v in d))
    if n > radius:
        s = radius / n
        t = [c + s * v for c, v in zip(center, d)]
    return tuple(t)
