"""Automatic variable and constraint scaling of a transcribed NLP (Betts' rules).

The NLP of :class:`~spectraltraj.ocp._nlp.Transcribed` is

    min f(w)   s.t.   lbg <= g(w) <= ubg,   lbx <= w <= ubx.

:class:`NLPScaling` hands IPOPT the equivalent problem in ``w_hat`` with

    w = d * w_hat + c,      f_hat = sf * f,      g_hat = dg * g        (d, dg, sf > 0)

and maps the solution back exactly: ``x = d x_hat + c``, ``f = f_hat / sf``,
``g = g_hat / dg``, ``lam_g = dg lam_g_hat / sf``, ``lam_x = lam_x_hat / (d sf)``
(stationarity of the scaled Lagrangian, ``d (sf grad f + J^T (dg lam_g_hat)) +
lam_x_hat = 0``, divided by ``d sf``).  The dynamics multipliers, hence the
costates of :class:`~spectraltraj.ocp.Solution`, are those of the original NLP.

Variables: one scale per group of rows of a decision block, over all its
nodes, so the collocation equations stay node-uniform.  A group
(:func:`_row_groups`) is one named state / control / parameter vector, the
rotation rows or the position rows of a body's node data, the angular or the
linear rows of twist samples, the free knots; rows of blocks it does not know
get one group each.

* every free entry of the group has finite, distinct bounds and some guess or
  fixed value of the group is nonzero: ``d = ub - lb`` (Betts, *Practical
  Methods for Optimal Control*, 2nd ed., sec. 4.8), unless that range exceeds
  1e4 times the largest guess / boundary value of the group (bounds used as
  "infinity"); then as below;
* a bounded group whose guess and fixed values are all zero keeps ``d = 1``:
  a box is not a unit, and nothing else sets one (docking's force box
  |f_i| <= 2 N with a zero-force guess: with ``d = 4``, ``motion="vector"`` on
  LGL 2 x 12 stopped at ``Maximum_Iterations_Exceeded`` (500 iterations, the
  objective 5e-6 relative above the optimum), with ``d = 2`` it took 202
  iterations, with ``d = 1`` 33 (unscaled 54));
* otherwise ``d`` is the group's magnitude: its largest finite bound, guess or
  fixed (boundary) value; a group that is zero everywhere keeps ``d = 1``;
* fixed entries (``lb == ub``: boundary values) share their group's scale;
* the Birkhoff derivative values ``V = h F`` are state increments and take the
  scale of their state.

Floors: no variable scale below :data:`MIN_SCALE` = 1 and no constraint factor
below :data:`MIN_ROW_FACTOR` = 1e-2.  IPOPT's termination tests act on the
scaled NLP: a scale ``d < 1`` loosens the dual-infeasibility test of its
variable by ``1 / d``, a factor ``dg < 1`` the feasibility test of its row by
``1 / dg``.  Measured on docking (tf = 400, Lagrange LGL 2 x 16, dual
quaternions; the orbit rate sets a rate scale 0.0011): the final attitude of
the re-integration 5.3e-6 deg without the variable floor (unscaled 5.4e-8),
1.4e-9 with it.  Rows with large Jacobian entries are scaled down (``dg = 1 /
max |J|``, at least 1e-2), rows with small ones up (no upper limit): scaling
the position node data of docking by 100 without scaling their kinematic rows
made those rows' Jacobian 100 times larger, and
with row factors floored at 1 (the earlier rule) ``motion="geodesic"`` and
``"vector"`` on LGL 2 x 12 stopped at ``Maximum_Iterations_Exceeded`` (500
iterations, objective 6e-6 above the optimum); with the factors down to 1e-2
they take 15 and 27 iterations (unscaled 104 and 54).  What a factor below 1
loosens is given back by IPOPT's ``constr_viol_tol``, set to ``tol`` on the
scaled NLP unless the user gives one (:meth:`NLPScaling.ipopt_options`), so
that every row is feasible to ``tol / MIN_ROW_FACTOR`` in its own units: docking-min-time LGL 16 x 2,
line of sight at the nodes -3.9e-6 deg with IPOPT's default ``constr_viol_tol``,
-3.9e-8 deg with it (unscaled -4.3e-7; ``tol * MIN_ROW_FACTOR`` gave -3e-10 but
made the bounded LQ of tests/test_scaling.py, states ~1e3, stop at
``Solved_To_Acceptable_Level``: rounding of its defects).  Without any floor (``dg``
far below 1e-2 at the guess) the line of sight was violated by 1.56 deg at the
nodes with ``Solve_Succeeded``.  The price of the floors: the scaled NLP is no
longer exactly unit invariant (the Betts slew with the torque 100 times
larger, t_f / 10, takes 29 instead of 33 iterations to the same point;
unscaled 71 vs 51; measured with the earlier row rule).

No shift (``c = 0``) by default: centring the bounded groups on ``[-1/2, 1/2]``
(``shift=True``) changed no iteration count on Birkhoff and gave mixed results
on Lagrange (IPOPT's steps are shift invariant up to its bound push).

Constraints: the collocation defects (``dyn``, ``int``, ``top``, ``end``
blocks) keep ``dg = 1``, their states' own units (Betts scales a defect like
its state, ``dg = 1 / d_x``; unit Jacobian row maxima for the defects divide the
Lagrange rows by ``max |D| ~ N^2 / 4`` and were measured worse, see below);
every other group (one per row of each block of ``tp.tags``: path, boundary,
event, attitude / pose kinematics, continuity constraints) gets ``dg = 1 / max
|J_ij|`` over the group, at least :data:`MIN_ROW_FACTOR`, ``J`` the Jacobian in
``w_hat`` at the initial point.

Objective: ``sf = 0.1 / max |df/dw_hat|`` at the initial point
(:data:`OBJECTIVE_GRADIENT`), and IPOPT's barrier floor ``mu_min`` multiplied
by ``sf`` (:meth:`NLPScaling.ipopt_options`): the barrier parameter has the
units of the objective, and with the default floor the complementarity gap
left in the objective grows as ``1 / sf``.

When to scale (``solve(..., scaling="auto")``, the default;
:func:`automatic_scaling`): a problem is *well scaled*
(:attr:`NLPScaling.well_scaled`) when every group's value magnitude (largest
guess or fixed value; its one-sided bound if those are zero), raised to the
floor :data:`MIN_SCALE` as its scale would be, is at most :data:`AUTO_RANGE` =
10, and the largest ``|df/dw_i| * max(magnitude_i, 1)`` is within a factor 10
of 1 (below 1e-8 it counts as 1: a guess stationary for the objective sets no
unit); it is then solved unscaled (exactly the NLP of ``scaling=False``),
otherwise scaled.  Bound *ranges* do not count: the double integrator's ``t_f``
bounds (0.1, 40) are a generous box, not a unit (scaled, its hp refinement of
tests/test_compare.py failed on objective noise of 6e-8); nor do magnitudes
below 1 (the floor keeps them at scale 1: body-thrust's guess perturbs the
rates by 0.015 rad/s).  Scaled: the Betts slew (torques 50 N m, ``t_f`` guess
34.3 s), docking, docking-min-time (positions 100 m, ``t_f`` 314 s),
helix-tracking (accelerations 21); unscaled: Bilimoria-Wie and the rest of the
slew catalogue, decoupled, body-thrust, the cart-pole (its force box |u| <= 20
with a zero guess is not a unit), the brachistochrone, the double integrator.

Measured (scripts/bench_scaling.py, IPOPT 3.14, MUMPS, same process;
"best" = runs reaching the best local optimum of the grid with
``Solve_Succeeded``; 36 eigenaxis guesses, start k: perturbation (0.05, 0.1,
0.2)[k % 3] rad, seed k; LGL 4 x 12; Betts slew = J diag(5621, 4547, 2364),
150 deg, |u| <= 50; "g" = largest entry of the scaled objective's gradient;
the columns g = 1, g = 0.1 and ``sf = 1`` scale variables and constraints
*without* the floors and were measured with the earlier row rule (factors floored
at 1, bounded zero-guess groups scaled by their range); "default" is
``scaling="auto"`` with the present rules):

====================  =============  =============  =============  =============  =============
problem, form          unscaled       default        g = 1          g = 0.1        ``sf = 1``
                       best, med. it  best, med. it  best, med. it  best, med. it  best, med. it
====================  =============  =============  =============  =============  =============
Betts, Lagrange        30 / 36, 71    35 / 36, 47    28 / 36, 51.5  31 / 36, 45.5  15 / 36, 68
Betts, Birkhoff        32 / 36, 59    32 / 36, 32.5  29 / 36, 40    32 / 36, 33.5  31 / 36, 44
Bilimoria-Wie, Lagr.   33 / 36, 40.5  = unscaled     28 / 36, 40.5  25 / 36, 38    34 / 36, 42
Bilimoria-Wie, Birk.   33 / 36, 46    = unscaled     29 / 36, 42    24 / 36, 42    33 / 36, 47.5
====================  =============  =============  =============  =============  =============

(``g = 0.01``, no floors: 32, 35, 18, 27 of 36.)  Every run reached
``Solve_Succeeded``; the others end in local optima 29.42-29.48 (Betts) and
3.285 (Bilimoria-Wie).  With 36 starts a count has a sampling spread of about
2 (binomial), so only differences of 4 or more mean anything.  The default
column with the earlier row rule: 34 / 36, 45.5 and 33 / 36, 33.  Which local
optimum a guess next to the eigenaxis saddle reaches depends on the metric of IPOPT's regularised steps and on the weight
of the objective against the barrier terms: a smaller objective factor helps
the Betts slew and hurts Bilimoria-Wie, and no scaled variant tried is as
good as the unscaled NLP on Bilimoria-Wie, whose units are already sensible
-- hence ``"auto"``.  From the library's default guess (perturbation 0.05 rad,
seed 0) the Betts slew reaches the best optimum with ``Solve_Succeeded`` on
Lagrange and Birkhoff, LGL and CGL 4 x 12 (48, 49, 31, 32 iterations;
unscaled 97, 80, 99, 110; t_f 5e-9 relative below the unscaled one: IPOPT's
bound relaxation acts on the scaled torque); at g = 1 without floors
Birkhoff LGL and CGL ended at 29.43, at g = 1 with the variable floor
Birkhoff CGL at 29.418.  The objective factor has a cost: IPOPT's ``tol``
acts on ``sf f``, so the bounded-LQ states of tests/test_scaling.py agree
with the unscaled solve to 3e-8 relative (1e-8 at g = 1).  Rejected earlier
(at g = 1): unit Jacobian row maxima for the defects too (they divide the
Lagrange rows by ``max |D| ~ N^2 / 4``: Betts Lagrange 4 / 24 of the best),
one group per row (the rates about the other axes scaled by the guess
perturbation), the final time left unscaled (the CLI's CGL 4 x 12
Bilimoria-Wie solve ended at 3.285).  IPOPT's ``mu_init`` does not matter
(``mu_strategy="adaptive"`` ignores it); a ``bound_push`` of 1e-3 or 1e-1 and
the final time scaled by its guess changed which default-guess solves ended
at 29.4 without curing it.

Under the default the 6-DOF docking problems are scaled: docking (tf = 400)
converges with every representation on the grids of tests/test_motion_docking.py
and agrees with the unscaled optimum; docking-min-time, whose NLP has many
local optima, lands in other ones than unscaled (LGL 16 x 2, ``path_points=4``:
t_f 255.590267 in 96 iterations against 258.409339 in 192; the 1 deg back-off
run of tests/test_motion_cli.py, 16 x 4: 255.761142 in 108 against 259.126112
in 228).

The factors ``dg`` are parameters of the scaled NLP, measured with the
solver's own Jacobian function after ``nlpsol`` is built (no second derivative
graph) and passed with the call.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["NLPScaling", "automatic_scaling", "check_scaling", "settled", "AUTO_RANGE", "OBJECTIVE_GRADIENT",
           "MIN_SCALE", "MIN_ROW_FACTOR"]

#: bounds wider than this times the group's largest value are treated as infinite
_RANGE_FACTOR = 1e4
#: no variable scale below this fraction of the largest group magnitude (round-off, not units)
_REL_FLOOR = 1e-12
#: IPOPT's default smallest barrier parameter (lowered to tol / 2 by IPOPT itself)
_MU_MIN = 1e-11
#: largest entry of the scaled objective's gradient at the initial point (``objective=True``)
OBJECTIVE_GRADIENT = 0.1
#: ``scaling="auto"`` solves the unscaled NLP when every variable scale and the objective factor
#: are within this factor of 1 (the problem is already in sensible units)
AUTO_RANGE = 10.0
#: smallest variable scale: a scale d < 1 loosens IPOPT's dual-infeasibility test of the variable by
#: 1 / d in its own units (module docstring: docking)
MIN_SCALE = 1.0
#: smallest constraint factor of the rows other than the collocation defects: a factor dg < 1 loosens
#: IPOPT's feasibility test of its row by 1 / dg in the row's units, so at most by 100 (module docstring)
MIN_ROW_FACTOR = 1e-2
#: bounds of the objective factor
_SF_LIMIT = 1e6
#: an objective gradient below this at the initial point sets no unit (the guess is stationary for
#: the objective: helix-tracking starts on the exact helix, J = 0, gradient 1e-15): ``sf = 1``
_FLAT = 1e-8
#: constraint blocks that are collocation defects of the state rows (factor 1: the states' own units)
_DEFECTS = ("dyn", "int", "top", "end")


class NLPScaling:
    """Scaling of the NLP of a transcribed problem.

    Parameters
    ----------
    tp : Transcribed
        The transcribed problem (``blocks``, ``tags``, ``wsym``, ``J``, ``gsym``,
        ``bounds()``).
    w0 : array_like, shape (n_w,)
        Initial point (its values set the scale of groups without finite bounds).
    shift : bool
        Centre the bounded groups on ``[-1/2, 1/2]``.
    constraints : bool
        Scale the constraint rows (else ``dg = 1``).
    objective : bool or float
        Scale the objective to a gradient of largest entry ``objective`` at ``w0``
        in the scaled variables (``True``: :data:`OBJECTIVE_GRADIENT`; ``False``: ``sf = 1``).

    Attributes
    ----------
    d, c : ndarray, shape (n_w,)
        Variable scale and shift, ``w = d w_hat + c``.
    magnitude : ndarray, shape (n_w,)
        Largest guess or fixed value of each entry's group (if those are all zero: its
        largest finite bound when it has a one-sided bound, else 1 -- a box is not a unit).
    dg : ndarray, shape (n_g,)
        Constraint factors (set by :meth:`calibrate`; ones before).
    sf : float
        Objective factor.
    nlp : dict
        The scaled NLP for ``casadi.nlpsol`` (``x``, ``p = [dg; sf]``, ``f``, ``g``).

    Examples
    --------
    >>> scale = NLPScaling(tp, w0)                                  # doctest: +SKIP
    >>> solver = ca.nlpsol("solver", "ipopt", scale.nlp, {"ipopt": scale.ipopt_options(opts)})  # doctest: +SKIP
    >>> res = scale.unscale(solver(**scale.arguments(solver, w0, lbx, ubx, lbg, ubg)))  # doctest: +SKIP
    """

    def __init__(self, tp, w0, shift=False, constraints=True, objective=True):
        self.tp = tp
        self.shift, self.scale_constraints = bool(shift), bool(constraints)
        if isinstance(objective, (bool, np.bool_)):
            target = OBJECTIVE_GRADIENT if objective else None
        else:
            try:
                target = float(objective)
            except (TypeError, ValueError):
                target = -1.0
            if not (np.isfinite(target) and target > 0):
                raise ValueError(f"Expected `objective` to be a bool or a positive number, got {objective!r}")
        self.scale_objective = target is not None
        w0 = np.asarray(w0, float).reshape(-1)
        self.d, self.c, self.magnitude = _variable_scales(tp, w0, self.shift)
        self.ng = int(tp.gsym.numel())
        self.groups = _constraint_groups(tp, self.ng)
        self._defects = _defect_rows(tp, self.ng)
        self.dg = np.ones(self.ng)
        self.sf = 1.0
        grad = np.asarray(ca.Function("grad_f", [tp.wsym], [ca.gradient(tp.J, tp.wsym)])(w0), float).reshape(-1)
        gm = float(np.max(np.abs(grad * self.d), initial=0.0))
        #: largest entry of the unscaled objective's gradient in the scaled variables at w0
        self.objective_gradient = gm
        #: largest ``|df/dw_i| * max(magnitude_i, MIN_SCALE)`` at w0 (the objective's sensitivity in the
        #: values' own sizes, as far as the floors let scaling act)
        self.objective_sensitivity = float(np.max(np.abs(grad * np.maximum(self.magnitude, MIN_SCALE)), initial=0.0))
        if self.scale_objective:
            if np.isfinite(gm) and gm > _FLAT:
                self.sf = float(np.clip(target / gm, 1.0 / _SF_LIMIT, _SF_LIMIT))
        wh = ca.MX.sym("w_hat", self.d.size)
        pars = ca.MX.sym("scale", self.ng + 1)
        fun = ca.Function("nlp_unscaled", [tp.wsym], [tp.J, tp.gsym])
        f, g = fun.call([ca.DM(self.d) * wh + ca.DM(self.c)], True, False)     # inlined
        self.nlp = {"x": wh, "p": pars, "f": pars[self.ng] * f, "g": pars[:self.ng] * g}

    def with_derivatives(self, derivatives, oracle):
        """The scaled NLP and its derivatives from the unscaled NLP's derivative functions.

        Parameters
        ----------
        derivatives : dict
            ``{"grad_f", "jac_g", "hess_lag"}`` of the unscaled NLP
            (:meth:`~spectraltraj.ocp._nlp.Transcribed.derivative_functions`, inputs ``x``
            (n_w,) and an empty ``p``).
        oracle : casadi.Function
            ``w -> (f, g)`` of the unscaled NLP, expandable to SX.

        Returns
        -------
        nlp : dict
            The scaled NLP in SX (``x`` (n_w,), ``p`` (n_g + 1,), ``f``, ``g``).
        functions : dict
            The scaled ``grad_f`` (``sf d * grad f``), ``jac_g`` (``diag(dg) J diag(d)``) and
            ``hess_lag`` (``diag(d) H(w, sf lam_f, dg lam_g) diag(d)``, upper triangle) for
            ``casadi.nlpsol``'s options, with the unscaled functions inside (their cached
            per-segment-type derivatives are reused as they are).
        """
        n, ng = self.d.size, self.ng
        D, C = ca.DM(self.d), ca.DM(self.c)
        xs, ps = ca.SX.sym("w_hat", n), ca.SX.sym("scale", ng + 1)
        f, g = oracle(D * xs + C)
        nlp = {"x": xs, "p": ps, "f": ps[ng] * f, "g": ps[:ng] * g}
        x, p = ca.MX.sym("x", n), ca.MX.sym("p", ng + 1)
        lf, lam = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
        w, dg, sf, p0 = D * x + C, p[:ng], p[ng], ca.MX(0, 1)
        Dm = ca.DM(ca.Sparsity.diag(n), self.d)
        f0, gr = derivatives["grad_f"](w, p0)
        g0, J = derivatives["jac_g"](w, p0)
        H = derivatives["hess_lag"](w, p0, sf * lf, dg * lam)
        Dg = ca.diag(dg)
        return nlp, {
            "grad_f": ca.Function("nlp_grad_f", [x, p], [sf * f0, sf * (D * gr)], ["x", "p"], ["f", "grad_f_x"]),
            "jac_g": ca.Function("nlp_jac_g", [x, p], [dg * g0, ca.mtimes(Dg, ca.mtimes(J, Dm))],
                                 ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [x, p, lf, lam], [ca.mtimes(Dm, ca.mtimes(H, Dm))],
                                    ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])}

    @property
    def well_scaled(self) -> bool:
        """The problem's values are already of order one in their own units, as far as the
        floors let scaling act: every group's :attr:`magnitude` (its largest guess or fixed
        value), raised to :data:`MIN_SCALE` as its scale would be, at most :data:`AUTO_RANGE`,
        and the objective's sensitivity in those sizes (:attr:`objective_sensitivity`; 0 counts
        as 1, and so does one below ``_FLAT``: a guess stationary for the objective sets no
        unit) within a factor :data:`AUTO_RANGE` of 1.  Ranges of bounds do not count (a generous
        ``t_f`` bound is not a unit); magnitudes below 1 do not either (the floor leaves such a
        group at scale 1: body-thrust's rates, perturbed by 0.015 rad/s in the guess, are not
        a reason to scale it)."""
        gm = self.objective_sensitivity if np.isfinite(self.objective_sensitivity) and \
            self.objective_sensitivity > _FLAT else 1.0
        return bool(np.all(np.maximum(self.magnitude, MIN_SCALE) <= AUTO_RANGE)
                    and 1.0 / AUTO_RANGE <= gm <= AUTO_RANGE)

    # ------------------------------------------------------------------ factors
    def ipopt_options(self, opts) -> dict:
        """IPOPT options for the scaled NLP: the barrier floor ``mu_min`` times ``sf``
        and, with scaled constraints, ``constr_viol_tol = tol`` unless given.

        The barrier parameter has the units of the objective; with the
        objective scaled by ``sf``, IPOPT's floor would leave a complementarity
        gap ``1 / sf`` times larger in the original objective.  The floor is
        the given ``mu_min`` or IPOPT's own default, ``min(1e-11, tol / 2,
        compl_inf_tol / 2)`` (a floor above ``tol`` would stall the last
        iterations: ``Search_Direction_Becomes_Too_Small``).

        A row factor ``dg < 1`` (down to :data:`MIN_ROW_FACTOR`) loosens the
        feasibility test of its row by ``1 / dg`` in the row's units; IPOPT's
        ``constr_viol_tol`` (default 1e-4) is therefore lowered to ``tol`` when
        ``opts`` has no ``constr_viol_tol`` of its own (a user's value is kept:
        ``opts`` are the merged options, and the library's defaults set none).
        ``acceptable_constr_viol_tol`` is left alone: an "acceptable" stop (which
        ``Solution.success`` counts, as IPOPT does, with ``status`` saying
        ``Solved_To_Acceptable_Level``) still needs the overall error, constraint
        violation included, below ``acceptable_tol`` (1e-8 in the library's
        defaults) in the scaled NLP, i.e. rows feasible to ``acceptable_tol /
        MIN_ROW_FACTOR`` in their own units.
        """
        out = dict(opts)
        mu_min = opts.get("mu_min")
        if mu_min is None:
            mu_min = min(_MU_MIN, 0.5 * float(opts.get("tol", 1e-8)), 0.5 * float(opts.get("compl_inf_tol", 1e-4)))
        out["mu_min"] = float(mu_min) * self.sf
        if self.scale_constraints and "constr_viol_tol" not in opts:
            out["constr_viol_tol"] = min(1e-4, float(opts.get("tol", 1e-8)))
        return out

    def calibrate(self, solver, w0):
        """Set ``dg`` at ``w0`` (original variables) from ``solver``'s Jacobian.

        ``solver`` is the ``nlpsol`` built on :attr:`nlp`; evaluated with unit
        parameters its ``nlp_jac_g`` is the Jacobian of the unscaled rows in
        ``w_hat`` (the column scaling is already in it).
        """
        x0 = self.scale_x(w0)
        p1 = np.ones(self.ng + 1)
        self.dg = np.ones(self.ng)
        if self.scale_constraints and self.ng:
            rows, _, vals = _triplets(solver.get_function("nlp_jac_g")(x0, p1)[1])
            a = np.abs(vals)
            a[~np.isfinite(a)] = 0.0
            gmax = np.zeros(int(self.groups.max()) + 1)
            np.maximum.at(gmax, self.groups[rows], a)
            s = np.where(gmax > 0, 1.0 / np.where(gmax > 0, gmax, 1.0), 1.0)
            self.dg = np.where(self._defects, 1.0, np.maximum(s[self.groups], MIN_ROW_FACTOR))
        return self

    @property
    def parameters(self) -> np.ndarray:
        """The NLP parameter vector ``[dg; sf]``."""
        return np.concatenate([self.dg, [self.sf]])

    # ------------------------------------------------------------------ maps
    def scale_x(self, w):
        """``w_hat = (w - c) / d`` (also for bounds: infinite stays infinite)."""
        return (np.asarray(w, float).reshape(-1) - self.c) / self.d

    def unscale_x(self, w_hat):
        """``w = d w_hat + c``."""
        return self.d * np.asarray(w_hat, float).reshape(-1) + self.c

    def arguments(self, solver, x0, lbx, ubx, lbg, ubg) -> dict:
        """Calibrate at ``x0`` and return the scaled call arguments of ``solver``."""
        self.calibrate(solver, x0)
        return dict(x0=self.scale_x(x0), lbx=self.scale_x(lbx), ubx=self.scale_x(ubx),
                    lbg=self.dg * np.asarray(lbg, float).reshape(-1),
                    ubg=self.dg * np.asarray(ubg, float).reshape(-1), p=self.parameters)

    def unscale(self, res) -> dict:
        """The solver's result in the original NLP (``x, f, g, lam_g, lam_x``; ``lam_p`` empty)."""
        out = dict(res)
        out["x"] = ca.DM(self.unscale_x(np.asarray(res["x"], float)))
        out["f"] = ca.DM(float(res["f"]) / self.sf)
        out["g"] = ca.DM(np.asarray(res["g"], float).reshape(-1) / self.dg)
        out["lam_g"] = ca.DM(self.dg * np.asarray(res["lam_g"], float).reshape(-1) / self.sf)
        out["lam_x"] = ca.DM(np.asarray(res["lam_x"], float).reshape(-1) / (self.d * self.sf))
        out["lam_p"] = ca.DM.zeros(0, 1)
        return out


def automatic_scaling(tp, w0, scaling):
    """The :class:`NLPScaling` that ``solve(..., scaling=scaling)`` uses, or None (unscaled NLP).

    Parameters
    ----------
    tp : Transcribed
    w0 : array_like, shape (n_w,)
        Initial point.
    scaling : bool, "auto" or dict
        ``False``: None; ``True``: ``NLPScaling(tp, w0)``; a dict: ``NLPScaling(tp, w0,
        **scaling)``; ``"auto"``: ``NLPScaling(tp, w0)`` unless it is
        :attr:`~NLPScaling.well_scaled` (then None: exactly the unscaled NLP).

    Returns
    -------
    NLPScaling or None
    """
    scaling = check_scaling(scaling)
    if isinstance(scaling, dict):
        return NLPScaling(tp, w0, **scaling)
    if scaling == "auto":
        sc = NLPScaling(tp, w0)
        return None if sc.well_scaled else sc
    return NLPScaling(tp, w0) if scaling else None


def settled(scaling, scaled):
    """``scaling`` validated, with ``"auto"`` replaced by an earlier solve's decision ``scaled``
    (``Solution.scaled``): the passes and warm starts that follow a solve are not re-judged from
    its optimum (the cart-pole, well scaled at its zero guess, has |u| 15 there)."""
    scaling = check_scaling(scaling)
    return bool(scaled) if scaling == "auto" else scaling


def check_scaling(scaling):
    """``scaling`` of :func:`~spectraltraj.ocp.solve` validated: a bool, ``"auto"`` or a dict of
    :class:`NLPScaling` options; a ValueError naming `scaling` otherwise."""
    if isinstance(scaling, dict):
        unknown = set(scaling) - {"shift", "constraints", "objective"}
        if unknown:
            raise ValueError(f"Unknown `scaling` option(s) {sorted(unknown)}; expected shift, constraints, objective")
        return scaling
    if isinstance(scaling, (bool, np.bool_)):
        return bool(scaling)
    if isinstance(scaling, str) and scaling == "auto":
        return scaling
    raise ValueError(f"Expected `scaling` to be True, False, 'auto' or a dict, got {scaling!r}")


# ----------------------------------------------------------------------------- helpers
def _variable_scales(tp, w0, shift):
    """Per-entry ``(d, c)`` from the groups' bounds and values (module docstring)."""
    b = tp.blocks
    lb, ub = (np.asarray(v, float).reshape(-1) for v in tp.bounds())
    d, c, mags = np.ones(w0.size), np.zeros(w0.size), np.ones(w0.size)
    groups = []          # (entries, finite range of the free entries or None, value magnitude, bound magnitude)
    for name in b.names:
        r, k = b.syms[name].shape
        idx = b.offsets[name] + np.arange(r * k).reshape((r, k), order="F")
        for rows in _row_groups(tp, name, r):
            j = idx[rows].reshape(-1)
            lo, hi = lb[j], ub[j]
            vmag = float(np.max(np.abs(w0[j]), initial=0.0))           # guess and fixed values
            bmag = max(float(np.max(np.abs(v[np.isfinite(v)]), initial=0.0)) for v in (lo, hi))
            free = lo < hi
            rng = None
            if free.any() and np.all(np.isfinite(lo[free])) and np.all(np.isfinite(hi[free])):
                rng = (float(np.min(lo[free])), float(np.max(hi[free])))
            groups.append((j, rng, vmag, bmag))
    top = max([max(v, m) for _, _, v, m in groups], default=0.0)
    floor = _REL_FLOOR * top if top > 0 else 1.0
    for j, rng, vmag, bmag in groups:
        # a bounded group with an all-zero guess keeps scale 1 and counts as magnitude 1 (its box is not a unit)
        mags[j] = vmag if vmag > 0 else (bmag if bmag > 0 and rng is None else 1.0)
        if rng is not None and 0 < vmag and rng[1] - rng[0] <= _RANGE_FACTOR * vmag:
            d[j] = rng[1] - rng[0]
            if shift:
                c[j] = 0.5 * (rng[0] + rng[1])
        else:
            mag = vmag if rng is not None else max(vmag, bmag)
            d[j] = max(mag, floor) if mag > 0 else 1.0
    d = np.maximum(d, MIN_SCALE)
    if "V" in b.names and "X" in b.names and b.syms["V"].shape[0] == b.syms["X"].shape[0]:
        rv, kv = b.syms["V"].shape          # V = h F: a state increment, scaled like its state
        o = b.offsets["V"]
        d[o:o + rv * kv] = np.tile(d[b.offsets["X"] + np.arange(rv)], kv)
        c[o:o + rv * kv] = 0.0
        mags[o:o + rv * kv] = np.tile(mags[b.offsets["X"] + np.arange(rv)], kv)
    return d, c, mags


def _row_groups(tp, name, nrows):
    """Rows of block ``name`` that share one scale (lists of row indices covering all rows)."""
    pr = tp.problem
    vecs = {"X": pr.states, "V": pr.states, "U": pr.controls, "p": pr.parameters}
    groups = []
    if name in vecs:
        groups += [list(range(v.slice.start, v.slice.stop)) for v in vecs[name]]
    if name in ("X", "V", "A"):
        for L in getattr(tp, "layout", []):
            sl = L.x_rows if name in ("X", "V") else L.a_rows
            if sl is None:
                continue
            end = min(sl.start + L.rep.rot_rows, sl.stop)
            groups += [list(range(sl.start, end)), list(range(end, sl.stop))]
    elif name == "knots":
        groups.append(list(range(nrows)))
    elif name.startswith("W"):
        groups += [list(range(min(3, nrows))), list(range(3, nrows))]
    groups = [g for g in groups if g]
    seen = [i for g in groups for i in g]
    if len(set(seen)) != len(seen) or not all(0 <= i < nrows for i in seen):
        groups, seen = [], []                 # layout not understood: one group per row
    return groups + [[i] for i in range(nrows) if i not in set(seen)]


def _constraint_groups(tp, ng):
    """Group index of every constraint (one group per row of each block of ``tp.tags``)."""
    grp = np.full(ng, -1, dtype=int)
    k = 0
    for off, shape in sorted(tp.tags.values(), key=lambda v: v[0]):
        r, cols = int(shape[0]), int(shape[1])
        m = r * cols
        grp[off:off + m] = k + (np.arange(m) % r)      # column-major: entry e is row e % r
        k += r
    rest = grp < 0                                     # constraints outside every tag: one group each
    grp[rest] = k + np.arange(int(rest.sum()))
    return grp


def _defect_rows(tp, ng):
    """Mask of the rows of the collocation defects of the state rows (``_DEFECTS`` blocks)."""
    out = np.zeros(ng, dtype=bool)
    b = tp.blocks
    if "X" not in b.names:
        return out
    nxs = b.syms["X"].shape[0]
    for tag, (off, shape) in tp.tags.items():
        kind = tag[0] if isinstance(tag, tuple) else tag
        if kind in _DEFECTS and int(shape[0]) == nxs:
            out[off:off + nxs * int(shape[1])] = True
    return out


def _triplets(M):
    """``(rows, cols, values)`` of the structural nonzeros of a CasADi sparse matrix."""
    sp = M.sparsity()
    colind = np.asarray(sp.colind(), dtype=int)
    cols = np.repeat(np.arange(sp.size2()), np.diff(colind))
    return np.asarray(sp.row(), dtype=int), cols, np.asarray(M.nonzeros(), float)
