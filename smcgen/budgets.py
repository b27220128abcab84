"""Size and work budgets that bound what a model file can make smcgen compute.

No model-file content may hang smcgen or exhaust its memory: every symbolic or
numeric step whose cost grows with the input is bounded by one of these
numbers, checked *before* the work is done, and exceeding one is an error that
says what was too large and what to change (docs/budgets.md). The bounds are
sizes and iteration counts, never wall-clock timeouts, so the outcome does not
depend on the machine and SymPy is never interrupted half-way.

Every shipped model stays far below every budget (docs/budgets.md gives the
margins); the numbers are generous for hand-written process models and small
against what the symbolic engine can do in a few seconds.

Expressions (model stage, :mod:`smcgen.model.expr`)

MAX_EXPR_CHARS
    Longest accepted expression text; the longest thesis equation is under 400
    characters.
MAX_NESTING
    Deepest nesting of parentheses and of the syntax tree of one expression.
MAX_EXPONENT
    Largest |exponent| of a power whose exponent is a number: a literal
    (``x**200``), a parameter (``x**n`` with ``n: 1e9``), or any exponent once
    parameters, let helpers and operating values are substituted (``2**T``
    with ``T`` near 400 is refused: write ``exp(T*log(2))``). Larger ones are
    almost surely typos, and exact arithmetic on them is unbounded.
MAX_CONSTANT
    Largest magnitude of a constant (sub-)expression: it must fit a double.
MAX_EXPONENT_DENOMINATOR
    Largest denominator q of an exact constant exponent p/q: a larger one (a float literal
    such as ``x**(1/6.8e16)``) is used as a double, since SymPy would look for exact roots of
    every numeric factor of the base with a root index of that size.
MAX_ROOT_DIGITS
    Most digits of an exact rational number raised to a fractional power
    (SymPy looks for its exact roots by factoring it): ``(296 + 1e-285)**0.5``
    is refused at the operating point or a test point; round the literals.
MAX_EXPR_NODES
    Largest expression tree, counted with every ``let:`` helper written out
    where it is used (``a2: a1*x + a1`` counts ``a1`` twice). A chain of
    helpers that each use the previous one twice doubles at every step; SymPy
    walks such a tree node by node, so its size is its cost.
MAX_MINMAX_NODES
    Largest arguments (tree nodes together) of one min() or max(): SymPy
    compares them symbolically when it builds the function.
MAX_EXPR_DEPTH
    Deepest expression tree with the helpers written out (Python's recursion
    limit bounds what SymPy and the code generator can walk).
MAX_DEGREE
    Largest polynomial degree of an expression with the helpers written out:
    nested powers multiply (``a2: (a1 + 1)**50`` with ``a1: (x + 1)**50`` has
    degree 2500). Exact evaluation at a rational point costs digits in
    proportion to the degree.

Analysis stage (:mod:`smcgen.analysis`, :mod:`smcgen.symbolic`)

MAX_STATES
    Most states of a nonlinear state-space process. The zero polynomial and the
    normal form are computed symbolically; 20 is far above the thesis's 3.
MAX_LINEAR_STATES
    Most states of an affine (linear) process, whose zeros, zero polynomial and
    steady state come from numeric linear algebra (decision 89): 150 states take
    seconds.
MAX_DERIVED_NODES
    Largest derived expression: a Lie derivative L_f^k h, L_g L_f^k h, Ψ_j.
    Repeated differentiation multiplies the size; every later step (testing
    for zero, generating C) is linear in it. A Lie derivative kept as an expression
    graph (decision 92) is refused beyond this many graph operations.
SYMPY_CHAIN_NODES
    Size of L_f^k h (tree nodes) from which the analysis continues the Lie chain
    as a CasADi expression graph (smcgen.analysis.graph) instead of a SymPy tree:
    the graph grows polynomially with the order where the tree grows
    geometrically. The synthesis still gets the SymPy form (within
    MAX_DERIVED_NODES). No shipped model comes near it.
MAX_EXPANDED_TERMS
    Largest number of terms that ``sympy.expand`` may produce, estimated
    before expanding from the tree (a product multiplies the terms of its
    factors; an integer power of a k-term sum has C(n + k - 1, k - 1)).
    ``(x + y + z + 1)**100`` would have 176 851 terms.
MAX_SIMPLIFY_NODES
    Largest expression (tree nodes, as for MAX_EXPR_NODES) that
    ``sympy.simplify`` and ``sympy.cancel`` are asked to prove zero; they are
    also not asked when expanding it would be over MAX_EXPANDED_TERMS. They are only tried on an
    expression that is zero at every random test point; above the budget the
    question is reported as undecidable instead.
MAX_UNCERTAIN_CORNERS
    Most corners of the uncertain-parameter box the analysis visits
    (2 ** number of uncertain parameters that enter one bound).
MAX_BOUND_BOXES
    Most boxes the interval branch and bound of ``bounds: certified`` evaluates for one
    bound (f_max or b_min). Running out is not an error: the bound is still guaranteed,
    only less tight, and the report gives its gap to the sampled value.

Steady-state refinement (:func:`smcgen.analysis.steady_state`)

NEWTON_MAX_ITERATIONS
    Damped Newton steps in double precision from the operating point.
NEWTON_MAX_HALVINGS
    Step halvings per Newton step while the residual does not decrease or is
    not finite (a square root of a negative level).
NEWTON_POLISH_STEPS
    Newton steps in NEWTON_DIGITS-digit arithmetic that polish the double
    solution (the result is the correctly rounded root).
NEWTON_DIGITS
    Working precision of the polishing steps.
"""
from __future__ import annotations

from smcgen.errors import AnalysisError

__all__ = [
    "BudgetExceeded",
    "MAX_EXPR_CHARS",
    "MAX_NESTING",
    "MAX_EXPONENT",
    "MAX_CONSTANT",
    "MAX_ROOT_DIGITS",
    "MAX_EXPR_NODES",
    "MAX_MINMAX_NODES",
    "MAX_EXPR_DEPTH",
    "MAX_DEGREE",
    "MAX_STATES",
    "MAX_LINEAR_STATES",
    "MAX_DERIVED_NODES",
    "SYMPY_CHAIN_NODES",
    "MAX_EXPANDED_TERMS",
    "MAX_SIMPLIFY_NODES",
    "MAX_UNCERTAIN_CORNERS",
    "MAX_BOUND_BOXES",
    "NEWTON_MAX_ITERATIONS",
    "NEWTON_MAX_HALVINGS",
    "NEWTON_POLISH_STEPS",
    "NEWTON_DIGITS",
]

MAX_EXPR_CHARS = 4000
MAX_NESTING = 50
MAX_EXPONENT = 100
MAX_CONSTANT = 1e300
MAX_ROOT_DIGITS = 30
#: Largest denominator of an exact fractional constant exponent; above it the exponent is
#: used as a double (SymPy's exact roots of numeric factors are unbounded otherwise).
MAX_EXPONENT_DENOMINATOR = 10_000
MAX_EXPR_NODES = 4000
MAX_MINMAX_NODES = 400
MAX_EXPR_DEPTH = 120
MAX_DEGREE = 1000

MAX_STATES = 20
MAX_LINEAR_STATES = 200
MAX_DERIVED_NODES = 100_000
SYMPY_CHAIN_NODES = 500
MAX_EXPANDED_TERMS = 20_000
MAX_SIMPLIFY_NODES = 600
MAX_UNCERTAIN_CORNERS = 1024
MAX_BOUND_BOXES = 10_000

NEWTON_MAX_ITERATIONS = 60
NEWTON_MAX_HALVINGS = 40
NEWTON_POLISH_STEPS = 8
NEWTON_DIGITS = 30


class BudgetExceeded(AnalysisError):
    """A budget of :mod:`smcgen.budgets` was exceeded; the message says which and what to change.

    An :class:`~smcgen.errors.AnalysisError`, so that the CLI reports it with exit
    status 2 wherever it arises; the model stage re-raises it as a located
    :class:`~smcgen.errors.ModelError`.
    """
