"""Smooth optimal-control problems for accuracy studies (no bang-bang, no attitude).

* :func:`cart_pole` -- the swing-up of Kelly (2017, SIAM Review, section 6):
  cart 1 kg, pole 0.3 kg of length 0.5 m, force ``|u| <= 20`` N, T = 2 s, from
  rest hanging down to rest upright 1 m away, minimise ``int u^2 dt``.
* :func:`brachistochrone` -- minimum time, speed ``v = sqrt(2 g y)`` gained by
  descent, to a point 1 (horizontal) by 0.4 (down) from the start: a smooth
  free-final-time problem with a closed-form answer (a cycloid).

Both return a :class:`spectraltraj.ocp.Problem`.
"""
from __future__ import annotations

import math

import casadi as ca
from scipy.optimize import brentq

from spectraltraj.ocp import Problem

__all__ = ["cart_pole", "brachistochrone", "brachistochrone_time"]

G = 9.81


def _positive(value, name):
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"Expected `{name}` to be a positive number, got {value!r}")
    return v


def cart_pole(cart_mass=1.0, pole_mass=0.3, length=0.5, distance=1.0, duration=2.0, umax=20.0) -> Problem:
    """Cart-pole swing-up (Kelly 2017), minimum force squared.

    States ``q = (x, theta)`` (theta = 0 hanging down, pi upright) and their
    rates; control the horizontal force ``u``.

    Returns
    -------
    Problem
    """
    m1, m2 = _positive(cart_mass, "cart_mass"), _positive(pole_mass, "pole_mass")
    ell, T = _positive(length, "length"), _positive(duration, "duration")
    umax = _positive(umax, "umax")
    d = float(distance)
    ocp = Problem("cart-pole")
    q = ocp.state("q", 2)
    dq = ocp.state("dq", 2)
    u = ocp.control("u", 1, lower=-umax, upper=umax)
    s, c = ca.sin(q[1]), ca.cos(q[1])
    den = m1 + m2 * (1 - c ** 2)
    ddx = (ell * m2 * s * dq[1] ** 2 + u + m2 * G * c * s) / den
    ddth = -(ell * m2 * c * s * dq[1] ** 2 + u * c + (m1 + m2) * G * s) / (ell * den)
    ocp.dynamics(q, dq)
    ocp.dynamics(dq, ca.vertcat(ddx, ddth))
    ocp.boundary(q, initial=[0.0, 0.0], final=[d, math.pi])
    ocp.boundary(dq, initial=[0.0, 0.0], final=[0.0, 0.0])
    ocp.set_time(tf=T)
    ocp.minimize_lagrange(u[0] ** 2)
    return ocp


def brachistochrone_time(xf=1.0, yf=0.4) -> float:
    """Closed-form minimum time of :func:`brachistochrone` (cycloid through the end point)."""
    phi = brentq(lambda p: (p - math.sin(p)) / (1 - math.cos(p)) - xf / yf, 1e-6, 2 * math.pi - 1e-6)
    r = yf / (1 - math.cos(phi))
    return phi * math.sqrt(r / G)


def brachistochrone(xf=1.0, yf=0.4) -> Problem:
    """Brachistochrone: ``x' = v sin(theta)``, ``y' = v cos(theta)`` (y down), ``v = sqrt(2 g y)``
    written as the state ``v' = g cos(theta)``; minimum time to ``(xf, yf)``."""
    xf, yf = _positive(xf, "xf"), _positive(yf, "yf")
    ocp = Problem("brachistochrone")
    x = ocp.state("x")
    y = ocp.state("y")
    v = ocp.state("v", lower=0.0)
    th = ocp.control("theta", lower=0.0, upper=math.pi, guess=1.0)
    ocp.dynamics(x, v * ca.sin(th))
    ocp.dynamics(y, v * ca.cos(th))
    ocp.dynamics(v, G * ca.cos(th))
    ocp.boundary(x, initial=0.0, final=xf)
    ocp.boundary(y, initial=0.0, final=yf)
    ocp.boundary(v, initial=0.0)
    T = brachistochrone_time(xf, yf)
    ocp.set_time(tf=None, tf_bounds=(0.1 * T, 10 * T), tf_guess=1.2 * T)
    ocp.minimize_mayer(ocp.tf)
    return ocp
