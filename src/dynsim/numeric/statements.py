"""C statements from expressions: common subexpressions shared (SymEngine's cse), sums
grouped by the factors that vary during a run, and large blocks split into functions.
"""

from __future__ import annotations

import symengine as se

from ..core.errors import ModelError


def _ccode(e, what: str) -> str:
    try:
        return se.ccode(e)
    except Exception as exc:  # SymEngine raises a bare RuntimeError('Not supported')
        if "(Expr, True)" in str(exc):
            raise ModelError(
                f"{what} contains a Piecewise without an 'otherwise' branch, so it has no "
                f"value outside its conditions: add a last branch (value, True): {e}"
            ) from exc
        raise ModelError(f"{what} cannot be written in C ({exc}): {e}") from exc


def _block(name_values, indent="    ", what: str = "the model") -> str:
    """C statements assigning each (target, expression) with shared subexpressions."""
    if not name_values:
        return ""
    targets = [n for n, _ in name_values]
    exprs = [v for _, v in name_values]
    reps, reduced = se.cse(exprs)
    lines = [f"{indent}const double {_ccode(s, what)} = {_ccode(v, what)};" for s, v in reps]
    lines += [f"{indent}{tgt} = {_ccode(v, what)};" for tgt, v in zip(targets, reduced)]
    return "\n".join(lines)


def _constant(e, known: dict) -> bool:
    """Whether e holds only parameters (C names p[k]) and numbers: fixed during a run."""
    c = known.get(e)
    if c is None:
        c = known[e] = all(str(s).startswith("p[") for s in e.free_symbols)
    return c


def grouped(e, known: dict | None = None):
    """A sum with its terms grouped by the factors that vary during a run.

    sum_k (c_k * f) = f * sum_k c_k, with f the product of a term's factors that hold a
    state, an input, t or a mode and c_k the rest (numbers and parameters), and the common
    factors of the c_k taken out of their sum: the mass matrix of the n-link pendulum,
    M_ij = sum_{k >= max(i, j)} m_k l_i l_j cos(q_i - q_j) expanded, becomes cos(q_i) cos(q_j)
    l_i l_j (m_j + ... + m_{n-1}) + ..., whose parameter sums recur across entries (and
    so become one common subexpression each). An exact rewrite (distributivity); only the
    rounding of the sum changes. Sums of fewer than 3 terms are left as they are.
    """
    if type(e).__name__ != "Add" or len(e.args) < 3:
        return e
    known = {} if known is None else known  # factor -> constant? (factors recur)
    groups: dict = {}
    order = []
    for term in e.args:
        factors = term.args if type(term).__name__ == "Mul" else (term,)
        flags = [_constant(f, known) for f in factors]
        vary = tuple(sorted((f for f, c in zip(factors, flags, strict=True) if not c),
                            key=str))
        const = [f for f, c in zip(factors, flags, strict=True) if c]
        if vary not in groups:
            groups[vary] = []
            order.append(vary)
        groups[vary].append(const)
    if len(order) == len(e.args):
        return e  # no two terms share their varying part
    out = []
    for vary in order:
        consts = groups[vary]
        common = set(consts[0])
        for c in consts[1:]:
            common &= set(c)
        common.discard(se.Integer(-1))
        rest = se.Add(*[se.Mul(*[f for f in c if f not in common]) for c in consts])
        out.append(se.Mul(*common, rest, *vary))
    return se.Add(*out)


#: A block of statements larger than this many expression nodes is split into functions
#: of about this size, each with the common subexpressions of its own statements (SymEngine's
#: cse and gcc's register allocation both grow faster than linearly with a block's size:
#: one 500 kB function of the 30-link pendulum took gcc -O1 59 s, 23 s of it in register
#: assignment). Smaller blocks are one function with one cse, as before.
SPLIT_NODES = 1000


def _nodes(e, seen: set) -> int:
    """The expression nodes of e not counted before (a DAG's size)."""
    if e in seen:
        return 0
    seen.add(e)
    return 1 + sum(_nodes(a, seen) for a in e.args)


def _chunks(name_values, limit: int) -> list[list]:
    """Consecutive (target, expression) groups of about ``limit`` nodes each."""
    out, cur, size, seen = [], [], 0, set()
    for tv in name_values:
        k = _nodes(tv[1], seen)
        if cur and size + k > limit:
            out.append(cur)
            cur, size, seen = [], 0, set()
            k = _nodes(tv[1], seen)
        cur.append(tv)
        size += k
    if cur:
        out.append(cur)
    return out


def _split_block(fname: str, decl: str, args: str, name_values,
                 what: str) -> tuple[str, str]:
    """(helper functions, body) computing the statements of ``name_values`` inside the
    function ``fname``(``decl``): one block when small, else parts of about SPLIT_NODES
    nodes, each a static function with its own common subexpressions (the parts write
    disjoint targets, in order)."""
    parts = _chunks(name_values, SPLIT_NODES) if name_values else []
    if len(parts) <= 1:
        return "", _block(name_values, what=what)
    helpers, calls = [], []
    void = " ".join(f"(void){a.strip()};" for a in args.split(","))
    for k, part in enumerate(parts):
        helpers += [f"static void {fname}_part{k}({decl}) {{", f"    {void}",
                    _block(part, what=what), "}"]
        calls.append(f"    {fname}_part{k}({args});")
    return "\n".join(helpers), "\n".join(calls)

