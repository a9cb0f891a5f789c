"""Box-Behnken designs for 3 to 7 factors (Box & Behnken 1960, Technometrics 2:455).

Each listed group of factors runs a 2^2 (or 2^3) factorial at +-1 while the others sit
at 0, then centre points. The groups are the published (partially) balanced incomplete
block arrangements; for k = 4 and 5 they are ordered so that the design splits into
orthogonal blocks (3 and 2 blocks). k = 4 with 3 centres is the 27-run plan of seed
003_ca625a8f385a6e5b.txt (Table 4).
"""

from __future__ import annotations

import numpy as np

from doe.designs._base import CodedDesign, center_points, check_count, check_k, labelled, stack
from doe.designs.factorial import yates
from doe.errors import UserError

GROUPS: dict[int, list[tuple[int, ...]]] = {
    3: [(0, 1), (0, 2), (1, 2)],
    4: [(0, 1), (2, 3), (0, 3), (1, 2), (0, 2), (1, 3)],
    5: [(0, 1), (0, 2), (2, 3), (3, 4), (1, 4), (0, 3), (0, 4), (1, 2), (1, 3), (2, 4)],
    6: [(0, 1, 3), (1, 2, 4), (2, 3, 5), (0, 3, 4), (1, 4, 5), (0, 2, 5)],
    7: [(3, 4, 5), (0, 5, 6), (1, 4, 6), (0, 1, 3), (2, 3, 6), (0, 2, 4), (1, 2, 5)],
}
# Number of orthogonal blocks each k allows (groups split evenly in the order above).
ORTHOGONAL_BLOCKS = {3: (1,), 4: (1, 3), 5: (1, 2), 6: (1,), 7: (1,)}
DEFAULT_CENTER = {3: 3, 4: 3, 5: 6, 6: 6, 7: 6}


def box_behnken(k: int, center: int | None = None, blocks: int = 1) -> CodedDesign:
    """Box-Behnken design: edge points then ``center`` centre points (split over blocks)."""
    k = check_k(k, "bbd", 3, 7)
    center = DEFAULT_CENTER[k] if center is None else check_count(center, "bbd: center")
    blocks = check_count(blocks, "bbd: blocks", 1)
    if blocks not in ORTHOGONAL_BLOCKS[k]:
        raise UserError(f"bbd with {k} factors can be run in {' or '.join(map(str, ORTHOGONAL_BLOCKS[k]))} "
                        f"orthogonal block(s), not {blocks}")
    if center % blocks:
        raise UserError(f"bbd: {center} centre points cannot be shared equally by {blocks} blocks")
    groups = GROUPS[k]
    per_block = len(groups) // blocks
    parts = []
    for b in range(blocks):
        for group in groups[b * per_block:(b + 1) * per_block]:
            pts = np.zeros((2 ** len(group), k))
            pts[:, list(group)] = yates(len(group))
            parts.append(labelled(pts, "edge", b + 1))
        parts.append(center_points(k, center // blocks, b + 1))
    info = {"groups": [[j + 1 for j in g] for g in groups], "center": center}
    return stack(*parts, info=info)
