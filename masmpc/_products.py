"""The terms of a :class:`masmpc.Library` as a tree of products (the evaluation of large inputs).

Every term is a product of one atom per variable (``|x_i|^e sgn(x_i)^o`` or a Hermite polynomial of a noisy
state, ``u_k^c``); terms that share a prefix of atoms share its product. :meth:`masmpc.Library.evaluate` and
``evaluate_unbiased`` use it for ``MIN_ROWS`` points or more, in blocks of ``BLOCK`` rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BLOCK", "MIN_ROWS", "ProductPlan", "power_table"]


def power_table(v: np.ndarray, pmax: int) -> np.ndarray:
    """Powers v^0..v^pmax of a 1-D array, shape (n, pmax + 1)."""
    out = np.empty((v.shape[0], pmax + 1))
    out[:, 0] = 1.0
    for p in range(1, pmax + 1):
        out[:, p] = out[:, p - 1] * v
    return out


#: Rows per block of the product-tree evaluation: the block's atom tables and partial products stay in the cache.
BLOCK = 4096
#: Points from which :meth:`masmpc.Library.evaluate` takes the tree (measured: at 128 points the tree and the one
#: pass of (n, K) factors per variable cost the same, 51-127 us; at 1 point the factors take half the tree's time).
MIN_ROWS = 128


@dataclass(frozen=True)
class ProductPlan:
    """The terms as a tree of products of per-variable atoms, shared prefixes computed once.

    Each variable ``v`` has the atoms its terms use (``atoms[v]``: ``(power, sign)`` pairs for a state, the
    powers for a control; atom index 0 is the constant 1). Term ``k`` is the product over ``v`` of one atom of each,
    evaluated as prefix products in the variables' order: ``steps`` are ``(dst, src, var, atom)``, slot ``dst`` =
    slot ``src`` (``-1``: the constant 1) times atom ``atom`` of variable ``var``, one multiply per distinct
    prefix (degree 6 in 3 states: 119 multiplies for 84 terms, against 3 x 84 gathers and multiplies of the
    factor route). ``term_slot[k]`` is term k's slot (``-1``: the constant term).
    """

    atoms: tuple[tuple, ...]
    hermite: tuple[bool, ...]
    steps: tuple[tuple[int, int, int, int], ...]
    term_slot: tuple[int, ...]
    n_slots: int

    @classmethod
    def of(cls, e, o, c, *, hermite: tuple[bool, ...]) -> ProductPlan:
        K, m = e.shape
        q = c.shape[1]
        cols, atoms = [], []
        for i in range(m):
            # a Hermite state's sign exponent is (e + o) mod 2: H_e(y) sgn(y)^((e + o) mod 2) (evaluate_unbiased)
            sg = (e[:, i] + o[:, i]) % 2 if hermite[i] else o[:, i]
            pairs = list(zip(e[:, i].tolist(), sg.tolist(), strict=True))
            cols.append(pairs)
            atoms.append(tuple(sorted(set(pairs) - {(0, 0)})))
        for k in range(q):
            cols.append(c[:, k].tolist())
            atoms.append(tuple(sorted(set(c[:, k].tolist()) - {0})))
        index = [{a: j + 1 for j, a in enumerate(av)} for av in atoms]
        steps, memo, term_slot = [], {(): -1}, []
        for t in range(K):
            prefix = ()
            for v in range(m + q):
                a = index[v].get(cols[v][t], 0)
                new = prefix + (a,)
                if new not in memo:
                    if a == 0:
                        memo[new] = memo[prefix]
                    else:
                        memo[new] = len(steps)
                        steps.append((len(steps), memo[prefix], v, a))
                prefix = new
            term_slot.append(memo[prefix])
        return cls(atoms=tuple(atoms), hermite=tuple(hermite) + (False,) * q, steps=tuple(steps),
                   term_slot=tuple(term_slot), n_slots=len(steps))

    def atom_table(self, v: int, values: np.ndarray, s2: float | None) -> list:
        """The atoms of variable ``v`` at ``values`` (b,): a list, entry 0 None (the constant 1)."""
        av = self.atoms[v]
        if not av:
            return [None]
        control = isinstance(av[0], int)
        pmax = max(av) if control else max(p for p, _ in av)
        tab = np.empty((pmax + 1, values.shape[0]))  # rows: contiguous powers
        tab[0] = 1.0
        if self.hermite[v]:
            tab[1] = values
            for p in range(1, pmax):
                tab[p + 1] = values * tab[p] - p * s2 * tab[p - 1]
        else:
            base = values if control else np.abs(values)
            for p in range(1, pmax + 1):
                tab[p] = tab[p - 1] * base
        if control:
            return [None] + [tab[p] for p in av]
        sign = np.sign(values) if any(sg for _, sg in av) else None
        return [None] + [tab[p] * sign if sg else tab[p] for p, sg in av]
