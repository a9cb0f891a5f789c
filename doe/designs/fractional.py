"""Two-level fractional factorials 2^(k-p): by generators ("D=ABC") or by resolution.

Generators name factors by letter (A, B, C, ... skipping I) or by factor name joined
with ``*`` or ``:`` (``h_dist=width*air_speed``); a leading ``-`` takes the other half.
By resolution (or run count) the generators are found by search: highest resolution,
then minimum aberration (fewest short defining words), the criterion of Fries &
Hunter (1980) behind the published tables (Montgomery, Design and Analysis of
Experiments, Table 8.14).
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence

import numpy as np

from doe.designs._base import CodedDesign, center_points, check_count, check_k, labelled, stack
from doe.designs.factorial import yates
from doe.designs.words import LETTERS, letter, popcount, word_factors, word_length_pattern, word_letters, word_name
from doe.designs.words import resolution as word_resolution
from doe.errors import UserError

_SEARCH_LIMIT = 50_000   # combinations of generator words searched exhaustively
_WORK_LIMIT = 10_000_000  # ... and defining words built (about a second)


def _parse_word(text: str, k: int, names: Sequence[str], where: str) -> int:
    text = text.strip()
    index = {n: j for j, n in enumerate(names)}
    if re.search(r"[*:]", text) or text in index:
        pieces = [p.strip() for p in re.split(r"[*:]", text)]
    elif re.fullmatch(r"[A-Za-z]+", text):
        pieces = list(text.upper())
        for ch in pieces:
            if ch not in LETTERS[:k]:
                raise UserError(f"{where}: letter {ch!r} is not one of the {k} factors "
                                f"({', '.join(letter(j) for j in range(k))}; I is skipped)")
        if len(set(pieces)) != len(pieces):
            raise UserError(f"{where}: a letter appears twice in {text!r}")
        return sum(1 << LETTERS.index(ch) for ch in pieces)
    else:
        raise UserError(f"{where}: cannot read {text!r}; write e.g. D=ABC or h_dist=width*air_speed")
    word = 0
    for p in pieces:
        if p in index:
            j = index[p]
        elif len(p) == 1 and p.upper() in LETTERS[:k]:
            j = LETTERS.index(p.upper())
        else:
            raise UserError(f"{where}: {p!r} is not a factor (factors: {', '.join(names) or 'A, B, ...'})")
        if word >> j & 1:
            raise UserError(f"{where}: factor {p!r} appears twice")
        word |= 1 << j
    return word


def parse_generators(generators, k: int, names: Sequence[str] = ()) -> list[tuple[int, int, int]]:
    """``"D=ABC, E=-AB"`` -> [(generated factor, word over base factors, sign)]."""
    if isinstance(generators, str):
        items = [g for g in re.split(r"[,;\s]+", generators.strip()) if g]
    else:
        items = [str(g).replace(" ", "") for g in generators]
    names = list(names) or [letter(j) for j in range(k)]
    out, generated = [], set()
    for item in items:
        where = f"generator {item!r}"
        if item.count("=") != 1:
            raise UserError(f"{where}: expected one '=', e.g. D=ABC")
        lhs, rhs = item.split("=")
        sign = 1
        if rhs.startswith("-"):
            sign, rhs = -1, rhs[1:]
        elif rhs.startswith("+"):
            rhs = rhs[1:]
        target = _parse_word(lhs, k, names, where)
        if popcount(target) != 1:
            raise UserError(f"{where}: the left side must be one factor")
        word = _parse_word(rhs, k, names, where)
        if popcount(word) < 2:
            raise UserError(f"{where}: the right side must be an interaction of two or more factors")
        if word & target:
            raise UserError(f"{where}: a factor cannot generate itself")
        j = target.bit_length() - 1
        if j in generated:
            raise UserError(f"{where}: factor {names[j]} is generated twice")
        generated.add(j)
        out.append((j, word, sign))
    for j, word, _ in out:
        bad = [names[i] for i in word_factors(word) if i in generated]
        if bad:
            raise UserError(f"generator for {names[j]}: uses generated factor(s) {', '.join(bad)}; "
                            "write generators in base factors only")
    if len(generated) >= k:
        raise UserError("generators leave no base factors")
    return out


def _signed_span(defining: Sequence[tuple[int, int]]) -> list[tuple[int, int]]:
    group = {0: 1}
    for w, s in defining:
        group.update({g ^ w: gs * s for g, gs in list(group.items())})
    return sorted(((w, s) for w, s in group.items() if w), key=lambda ws: (popcount(ws[0]), ws[0]))


def _score(words, k):
    res = word_resolution(words) or k + 1
    return (res, tuple(-c for c in word_length_pattern(words, k)))


def search_generators(k: int, p: int) -> tuple[list[tuple[int, int, int]], bool]:
    """Generators for the last p factors: max resolution, then minimum aberration.

    Returns (generators, exhaustive): exhaustive is False when even the narrowed search
    space was too large and a greedy choice improved by single exchanges is returned
    (not guaranteed to be of minimum aberration).
    """
    base = k - p
    candidates = [w for w in range(1, 2**base) if popcount(w) >= 2]
    if len(candidates) < p:
        raise UserError(f"a 2^({k}-{p}) fraction does not exist: {2**base} runs cannot carry {k} factors")
    # Prefer long words first so ties resolve to the conventional generators.
    candidates.sort(key=lambda w: (-popcount(w), w))

    def defining(choice):
        return [w | 1 << (base + i) for i, w in enumerate(choice)]

    def score_of(choice):
        return _score(_signed_words(defining(choice)), k)

    def exhaustive_best(pool):
        return tuple(_best_combination(pool, p, base, k))

    def small(pool):
        n_combos = math.comb(len(pool), p)
        return n_combos <= _SEARCH_LIMIT and n_combos * 2**p <= _WORK_LIMIT

    if small(candidates):
        return [(base + i, w, 1) for i, w in enumerate(exhaustive_best(candidates))], True
    # Greedy choice, then single exchanges while the score improves ...
    chosen: list[int] = []
    for _ in range(p):
        rest = [w for w in candidates if w not in chosen]
        chosen.append(max(rest, key=lambda w: score_of(chosen + [w])))
    score = score_of(chosen)
    improved = True
    while improved:
        improved = False
        for i in range(p):
            for w in candidates:
                if w in chosen:
                    continue
                trial = chosen[:i] + [w] + chosen[i + 1:]
                s = score_of(trial)
                if s > score:
                    chosen, score, improved = trial, s, True
    # ... which proves resolution R is reachable; a design of resolution >= R has every
    # generator word at least R - 1 long, so searching those alone is still exhaustive.
    narrowed = [w for w in candidates if popcount(w) >= score[0] - 1]
    if small(narrowed):
        best = exhaustive_best(narrowed)
        if score_of(best) >= score:
            return [(base + i, w, 1) for i, w in enumerate(best)], True
    best = tuple(chosen)
    return [(base + i, w, 1) for i, w in enumerate(best)], False


def _best_combination(pool: Sequence[int], p: int, base: int, k: int, batch: int = 20_000) -> list[int]:
    """The p words of ``pool`` (over the base factors) whose fraction scores best.

    Vectorised over all combinations: the 2^p - 1 defining words of each choice are built
    by XOR, one subset at a time, and ranked by resolution, then word-length pattern.
    """
    if len(pool) < p:
        raise ValueError(f"a pool of {len(pool)} words has no choice of {p}")
    words_of = np.asarray(pool, dtype=np.int64)
    table = np.array([popcount(w) for w in range(2**base)], dtype=np.int16)
    subset_bits = np.array([popcount(s) for s in range(2**p)], dtype=np.int16)
    best_key: tuple[int, ...] | None = None
    best_choice: list[int] = []
    combos = itertools.combinations(range(len(words_of)), p)
    while True:
        chunk = np.fromiter(itertools.chain.from_iterable(itertools.islice(combos, batch)), dtype=np.int64)
        if chunk.size == 0:
            break
        idx = chunk.reshape(-1, p)
        words = words_of[idx]                                # m x p base words
        products = np.zeros((len(idx), 2**p), dtype=np.int64)
        for sub in range(1, 2**p):
            low = (sub & -sub).bit_length() - 1
            products[:, sub] = products[:, sub & (sub - 1)] ^ words[:, low]
        lengths = table[products[:, 1:]] + subset_bits[1:]  # defining-word lengths
        res = lengths.min(axis=1)
        counts = [(lengths == length).sum(axis=1) for length in range(3, k + 1)]
        # lexsort: last key is primary -> resolution (max), then fewest short words
        order = np.lexsort(tuple(c for c in reversed(counts)) + (-res,))
        top = order[0]
        key = (int(res[top]),) + tuple(-int(c[top]) for c in counts)
        if best_key is None or key > best_key:
            best_key, best_choice = key, [int(w) for w in words[top]]
    return best_choice


def _signed_words(words):
    return [w for w, _ in _signed_span([(w, 1) for w in words])]


def fractional(k: int, generators=None, resolution: int | None = None, runs: int | None = None,
               center: int = 0, names: Sequence[str] = ()) -> CodedDesign:
    """A 2^(k-p) fraction in standard order of its base factors, with centre points.

    Give ``generators`` ("D=ABC") or ``resolution`` (3, 4, 5, ...: the smallest fraction
    of at least that resolution) or ``runs`` (a power of two). ``info`` holds the
    generators, defining relation, resolution, word-length pattern and alias chains.
    """
    k = check_k(k, "fractional", 3, 25)
    names = list(names) or [letter(j) for j in range(k)]
    exhaustive = True
    if generators is not None and (resolution is not None or runs is not None):
        raise UserError("fractional: give generators, or resolution/runs, not both")
    if generators is not None:
        gens = parse_generators(generators, k, names)
        if not gens:
            raise UserError("fractional: no generators given; use factorial2 for a full factorial")
    else:
        if runs is not None:
            runs = check_count(runs, "fractional: runs", 4)
            if runs & (runs - 1):
                raise UserError(f"fractional: runs must be a power of two, not {runs}")
            p = k - int(math.log2(runs))
            if p < 1:
                raise UserError(f"fractional: {runs} runs is a full factorial (or more) for {k} factors")
        elif resolution is not None:
            resolution = check_count(resolution, "fractional: resolution", 3)
            reaching = None
            for trial in range(k - 2, 0, -1):
                if 2 ** (k - trial) < k + 1:
                    continue
                g, ex = search_generators(k, trial)
                words = _signed_words([w | 1 << j for j, w, _ in g])
                if (word_resolution(words) or 99) >= resolution:
                    reaching = trial
                    break
            if reaching is None:
                raise UserError(f"fractional: no fraction of {k} factors reaches resolution {resolution}; "
                                "use factorial2 (full factorial)")
            p = reaching
        else:
            raise UserError("fractional: give generators (e.g. D=ABC) or resolution (e.g. 4) or runs")
        gens, exhaustive = search_generators(k, p)
    generated = {j for j, _, _ in gens}
    base = [j for j in range(k) if j not in generated]
    core = yates(len(base))
    coded = np.zeros((core.shape[0], k))
    coded[:, base] = core
    for j, word, sign in gens:
        coded[:, j] = sign * np.prod(coded[:, word_factors(word)], axis=1)
    defining = [(w | 1 << j, s) for j, w, s in gens]
    words = _signed_span(defining)
    info = {
        "generators": [f"{letter(j)}={'-' if s < 0 else ''}{word_letters(w)}" for j, w, s in gens],
        "defining_relation": "I = " + " = ".join(("-" if s < 0 else "") + word_letters(w) for w, s in words),
        "resolution": word_resolution([w for w, _ in words]),
        "word_length_pattern": word_length_pattern([w for w, _ in words], k),
        "aliases": alias_chains(words, k, names),
        "letters": {letter(j): names[j] for j in range(k)},
        "minimum_aberration_search": "exhaustive" if exhaustive else "greedy+exchange",
        "runs_factorial": int(core.shape[0]),
    }
    return stack(labelled(coded, "factorial"), center_points(k, center), info=info)


def alias_chains(words: Sequence[tuple[int, int]], k: int, names: Sequence[str], order: int = 3) -> dict:
    """Alias chain of each main effect and two-factor interaction, up to ``order``-factor terms.

    ``{"A": ["B:C:D"], "A:B": ["-C:D"]}``: the effect is estimated together with these.
    Effects that are themselves aliased with an earlier listed effect are not repeated.
    """
    chains, seen = {}, set()
    effects = [1 << j for j in range(k)] + [(1 << i) | (1 << j) for i, j in itertools.combinations(range(k), 2)]
    for e in effects:
        if e in seen:
            continue
        aliases = sorted(((e ^ w, s) for w, s in words), key=lambda ws: (popcount(ws[0]), ws[0]))
        seen.add(e)
        seen.update(a for a, _ in aliases)
        shown = [("-" if s < 0 else "") + word_name(a, names) for a, s in aliases if popcount(a) <= order]
        chains[word_name(e, names)] = shown
    return chains
