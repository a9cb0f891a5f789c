"""Split a two-level (fractional) factorial into 2^b blocks by confounding interactions.

The block words are chosen so that, after multiplying by the defining relation, the
shortest word confounded with blocks is as long as possible (main effects and
two-factor interactions stay clear of blocks whenever the run count allows).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from doe.designs.words import popcount, span, word_factors
from doe.errors import UserError


def _effective_length(word: int, defining: Sequence[int]) -> int:
    return min(popcount(word ^ d) for d in [0, *defining])


def block_words(k: int, n_blocks: int, defining: Sequence[int] = ()) -> tuple[list[int], str | None]:
    """b words (2^b = n_blocks) whose products are as long as possible, and a warning.

    The warning names the case where a two-factor interaction has to be confounded
    with blocks (e.g. 2^4 in 4 blocks); main effects confounded is an error.
    """
    if n_blocks & (n_blocks - 1) or n_blocks < 2:
        raise UserError(f"blocks for a two-level factorial must be a power of two (2, 4, 8), not {n_blocks}")
    b = int(math.log2(n_blocks))
    defining = list(defining)
    candidates = [w for w in range(1, 2**k) if popcount(w) >= 2 and w not in defining]
    candidates.sort(key=lambda w: (-_effective_length(w, defining), -popcount(w), w))
    candidates = candidates[:40]
    best: tuple[int, ...] | None = None
    best_score: tuple[int, ...] = ()
    for combo in itertools.combinations(candidates, b):
        words = span(combo)
        if len(words) != 2**b - 1 or any(w in defining for w in words):
            continue
        lengths = sorted(_effective_length(w, defining) for w in words)
        score = tuple(lengths)
        if best is None or score > best_score:
            best, best_score = combo, score
    if best is None or best_score[0] < 2:
        raise UserError(f"{n_blocks} blocks would confound blocks with main effects of this "
                        "factorial; use fewer blocks")
    warning = None
    if best_score[0] == 2:
        warning = (f"with {n_blocks} blocks a two-factor interaction is confounded with blocks "
                   "(see block_generators and their products)")
    return list(best), warning


def block_of(coded: np.ndarray, words: list[int]) -> np.ndarray:
    """1-based block of each two-level row from the signs of the block words."""
    block = np.zeros(coded.shape[0], dtype=int)
    for i, w in enumerate(words):
        sign = np.prod(np.sign(coded[:, word_factors(w)]), axis=1)
        block += (sign > 0).astype(int) << i
    return block + 1
