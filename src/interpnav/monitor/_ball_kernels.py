"""numba kernels of :class:`interpnav.monitor.ball_index.CompiledBallIndex` (imported lazily:
this module imports numba).

``build_tree`` grows a KD tree by median splits on the widest human coordinate of each node,
reordering a copy of the points (and their codes and original rows) into leaf order. Every node
keeps its tight bounding box in all coordinates and the histogram of its points' codes.
``query_ball`` walks it with an explicit stack and answers both balls of one query point at once;
``query_knn`` finds the k nearest samples, ordered by (squared distance, row).

Exactness rests on monotone rounding: for a point ``p`` in a box ``[lo, hi]`` and a query ``q``,
``|fl(p - q)|`` lies between the rounded distance of ``q`` to the box and the rounded distance of
``q`` to the box's far corner, squaring and adding non-negative terms are monotone too, so box
sums summed in the same coordinate order as a point's bound that point's sum exactly: a node is
skipped or counted whole only when every one of its points would be.
"""

from typing import Any

import numpy as np
from numba import njit

#: Deepest stack a query can need: the tree's depth is log2(n / leaf) < 64 for any n we index.
_STACK_DEPTH = 256


@njit(cache=True, nogil=True)
def _count_nodes(n: int, leaf_size: int) -> int:
    sizes = np.empty(_STACK_DEPTH, dtype=np.int64)
    sizes[0] = n
    top = 1
    count = 0
    while top > 0:
        top -= 1
        size = sizes[top]
        count += 1
        if size > leaf_size:
            half = size // 2
            sizes[top] = half
            sizes[top + 1] = size - half
            top += 2
    return count


@njit(cache=True, nogil=True)
def _swap_rows(
    points: np.ndarray, codes: np.ndarray, rows: np.ndarray, a: int, b: int, k: int
) -> None:
    for j in range(k):
        tmp = points[a, j]
        points[a, j] = points[b, j]
        points[b, j] = tmp
    tc = codes[a]
    codes[a] = codes[b]
    codes[b] = tc
    tr = rows[a]
    rows[a] = rows[b]
    rows[b] = tr


@njit(cache=True, nogil=True)
def _select(
    points: np.ndarray,
    codes: np.ndarray,
    rows: np.ndarray,
    start: int,
    end: int,
    kth: int,
    dim: int,
) -> None:
    """Reorder rows ``[start, end)`` so that row ``kth`` holds the value of that rank in column
    ``dim``, smaller-or-equal values before it and larger-or-equal after (Hoare's select)."""
    k = points.shape[1]
    left = start
    right = end - 1
    while right > left:
        mid = (left + right) // 2
        a = points[left, dim]
        b = points[mid, dim]
        c = points[right, dim]
        # Median of three keeps sorted runs (resampled data) from the quadratic worst case.
        if a < b:
            pivot = b if b < c else (c if a < c else a)
        else:
            pivot = a if a < c else (c if b < c else b)
        i = left
        j = right
        while i <= j:
            while points[i, dim] < pivot:
                i += 1
            while points[j, dim] > pivot:
                j -= 1
            if i <= j:
                _swap_rows(points, codes, rows, i, j, k)
                i += 1
                j -= 1
        if kth <= j:
            right = j
        elif kth >= i:
            left = i
        else:
            break


@njit(cache=True, nogil=True)
def build_tree(
    points: np.ndarray, codes: np.ndarray, n_codes: int, n_split: int, leaf_size: int
) -> tuple[Any, ...]:
    """The KD tree of ``points`` (n, k), n >= 1, split on the first ``n_split`` coordinates.

    Returns the leaf blocks (n * (k + 1),) (the leaf of points ``[s, s + m)`` holds from
    ``(k + 1) * s`` on its m values of coordinate 0, then of coordinate 1, ..., then m codes),
    the original rows in leaf order, per node ``(start, end, left child)`` (n_nodes, 3) (left
    child -1 at leaves; the right child is the node after the left one), boxes (n_nodes, 2, k)
    (lower then upper corner) and code histograms (n_nodes, n_codes); a node's children have
    larger numbers than it.
    """
    n, k = points.shape
    ordered = points.copy()
    ordered_codes = codes.copy()
    rows = np.arange(n, dtype=np.int64)
    n_nodes = _count_nodes(n, leaf_size)
    nodes = np.full((n_nodes, 3), -1, dtype=np.int64)
    boxes = np.empty((n_nodes, 2, k), dtype=np.float64)
    hist = np.zeros((n_nodes, n_codes), dtype=np.int32)

    st_node = np.empty(_STACK_DEPTH, dtype=np.int64)
    st_start = np.empty(_STACK_DEPTH, dtype=np.int64)
    st_end = np.empty(_STACK_DEPTH, dtype=np.int64)
    st_node[0] = 0
    st_start[0] = 0
    st_end[0] = n
    top = 1
    next_node = 1
    while top > 0:
        top -= 1
        node = st_node[top]
        s = st_start[top]
        e = st_end[top]
        nodes[node, 0] = s
        nodes[node, 1] = e
        for j in range(k):
            boxes[node, 0, j] = ordered[s, j]
            boxes[node, 1, j] = ordered[s, j]
        for i in range(s + 1, e):
            for j in range(k):
                v = ordered[i, j]
                if v < boxes[node, 0, j]:
                    boxes[node, 0, j] = v
                elif v > boxes[node, 1, j]:
                    boxes[node, 1, j] = v
        if e - s <= leaf_size:
            for i in range(s, e):
                hist[node, ordered_codes[i]] += 1
            continue
        widest = 0
        width = -1.0
        for j in range(n_split):
            w = boxes[node, 1, j] - boxes[node, 0, j]
            if w > width:
                width = w
                widest = j
        mid = s + (e - s) // 2
        _select(ordered, ordered_codes, rows, s, e, mid, widest)
        # Siblings are numbered together after their parent, so a node needs only its left
        # child's number and a reverse sweep meets children before parents.
        left_node = next_node
        next_node += 2
        nodes[node, 2] = left_node
        st_node[top] = left_node + 1
        st_start[top] = mid
        st_end[top] = e
        st_node[top + 1] = left_node
        st_start[top + 1] = s
        st_end[top + 1] = mid
        top += 2
    for node in range(n_nodes - 1, -1, -1):
        child = nodes[node, 2]
        if child >= 0:
            for c in range(n_codes):
                hist[node, c] = hist[child, c] + hist[child + 1, c]
    # Each leaf's points and codes in one contiguous block, coordinate by coordinate (codes,
    # exact small integers, as the last row): a leaf costs one stream of memory, not k + 1, and
    # its distances vectorize.
    packed = np.empty(n * (k + 1), dtype=np.float64)
    for node in range(n_nodes):
        if nodes[node, 2] < 0:
            s = nodes[node, 0]
            m = nodes[node, 1] - s
            base = (k + 1) * s
            for j in range(k):
                for i in range(m):
                    packed[base + j * m + i] = ordered[s + i, j]
            for i in range(m):
                packed[base + k * m + i] = ordered_codes[s + i]
    return packed, rows, nodes, boxes, hist


@njit(cache=True, nogil=True, inline="always")
def _add_box_sq(
    boxes: np.ndarray, node: int, q: np.ndarray, first: int, last: int, total: float
) -> float:
    """``total`` plus the squared distance of ``q`` to the box of ``node`` in coordinates
    ``[first, last)``, added in column order (so, by monotone rounding, never more than any of
    the box's points' sums over the same coordinates)."""
    for j in range(first, last):
        # Branch-free (whether q is below, inside or above the box is a coin toss at the
        # nodes a walk visits): d is a - x below, x - b above and 0 inside, where adding
        # 0.0 leaves the sum as it was, so the sums are the branchy form's bit for bit.
        d = max(boxes[node, 0, j] - q[j], q[j] - boxes[node, 1, j], 0.0)
        total += d * d
    return total


@njit(cache=True, nogil=True, inline="always")
def _add_leaf_sq(
    packed: np.ndarray, base: int, m: int, q: np.ndarray, first: int, last: int, out: np.ndarray
) -> None:
    """``out[:m] +=`` the squared differences of a leaf's ``m`` points (block at ``base``) from
    ``q`` in coordinates ``[first, last)``: coordinate by coordinate, the same sums in the same
    order as one point at a time, in a loop the compiler vectorizes."""
    for j in range(first, last):
        x = q[j]
        offset = base + j * m
        for i in range(m):
            d = packed[offset + i] - x
            out[i] += d * d


@njit(cache=True, nogil=True, inline="always")
def _add_row_sq(
    points: np.ndarray, i: int, q: np.ndarray, first: int, last: int, total: float
) -> float:
    """``total`` plus the squared differences of row ``i`` of ``points`` from ``q`` in
    coordinates ``[first, last)``, in column order (the buffer's rows)."""
    for j in range(first, last):
        d = points[i, j] - q[j]
        total += d * d
    return total


@njit(cache=True, nogil=True)
def sort_non_negative(values: np.ndarray, low_bits: int) -> None:
    """Sort non-negative int64 ``values`` in place by ``value >> low_bits``, stably: a
    byte-wise radix sort over the bytes above ``low_bits`` (a multiple of 8), the bytes every
    value shares skipped. A ball's ~300 rows took ~10 us with ``ndarray.sort``."""
    n = values.size
    if n < 2:
        return
    largest = 0
    for i in range(n):
        largest = max(largest, values[i])
    counts = np.empty(256, dtype=np.int64)
    source = values
    target = np.empty(n, dtype=np.int64)
    in_values = True
    shift = low_bits
    # (A shift by 64 or more is undefined in the compiled code: stop at the last byte.)
    while shift < 64 and (largest >> shift) > 0:
        for b in range(256):
            counts[b] = 0
        for i in range(n):
            counts[(source[i] >> shift) & 0xFF] += 1
        if counts[(source[0] >> shift) & 0xFF] != n:
            total = 0
            for b in range(256):
                c = counts[b]
                counts[b] = total
                total += c
            for i in range(n):
                value = source[i]
                b = (value >> shift) & 0xFF
                target[counts[b]] = value
                counts[b] += 1
            source, target = target, source
            in_values = not in_values
        shift += 8
    if not in_values:
        for i in range(n):
            values[i] = source[i]


@njit(cache=True, nogil=True)
def query_ball(
    packed: np.ndarray,
    rows: np.ndarray,
    nodes: np.ndarray,
    boxes: np.ndarray,
    hist: np.ndarray,
    buffer_points: np.ndarray,
    buffer_codes: np.ndarray,
    n_buffer: int,
    q: np.ndarray,
    n_human: int,
    radius_sq: float,
    n_codes: int,
    leaf_size: int,
    full: np.ndarray,
) -> tuple[np.ndarray, int, int]:
    """Per-code counts and size of the ball in the first ``n_human`` coordinates, and the
    number of samples in the ball in all coordinates, whose original rows go to ``full``
    ascending (buffer rows, numbered from the tree's size on, follow the tree's) when it has
    room for them all (otherwise ``full`` holds no meaning). ``leaf_size`` bounds the points of
    a leaf.

    ``full`` is the caller's: growing an output array inside the kernel made the whole walk
    ~1.7x slower (measured), so a caller whose ``full`` is too small grows it and asks again.
    """
    k = boxes.shape[2]
    n_tree = rows.size
    hist_width = hist.shape[1]
    counts = np.zeros(n_codes, dtype=np.int64)
    size = 0
    capacity = full.size
    n_full = 0
    human_sq = np.empty(leaf_size, dtype=np.float64)
    full_sq = np.empty(leaf_size, dtype=np.float64)
    # Per stack entry: bit 1 = the node lies wholly inside the human ball, bit 2 = wholly
    # outside the full ball; both hold for the node's children too.
    st_node = np.empty(_STACK_DEPTH, dtype=np.int64)
    st_flag = np.empty(_STACK_DEPTH, dtype=np.int64)
    st_node[0] = 0
    st_flag[0] = 0
    top = 1
    while top > 0:
        top -= 1
        node = st_node[top]
        flag = st_flag[top]
        inside = (flag & 1) != 0
        outside_full = (flag & 2) != 0
        if not (inside and outside_full):
            near = _add_box_sq(boxes, node, q, 0, n_human, 0.0)
            if near > radius_sq:
                continue
            if not inside:
                far = 0.0
                for j in range(n_human):
                    da = boxes[node, 0, j] - q[j]
                    db = boxes[node, 1, j] - q[j]
                    far += max(da * da, db * db)
                inside = far <= radius_sq
            if not outside_full:
                outside_full = _add_box_sq(boxes, node, q, n_human, k, near) > radius_sq
        s = nodes[node, 0]
        e = nodes[node, 1]
        if inside and outside_full:
            size += e - s
            for c in range(hist_width):
                counts[c] += hist[node, c]
            continue
        child = nodes[node, 2]
        if child >= 0:
            child_flag = (1 if inside else 0) | (2 if outside_full else 0)
            st_node[top] = child + 1
            st_flag[top] = child_flag
            st_node[top + 1] = child
            st_flag[top + 1] = child_flag
            top += 2
            continue
        m = e - s
        for i in range(m):
            human_sq[i] = 0.0
        base = (k + 1) * s
        _add_leaf_sq(packed, base, m, q, 0, n_human, human_sq)
        n_inside = 0
        for i in range(m):
            n_inside += int(human_sq[i] <= radius_sq)
        # A third of the points scanned lie in leaves whose box meets the ball but none of
        # whose points do (measured at 1M samples): they need no per-point counting.
        if n_inside == 0:
            continue
        size += n_inside
        if n_inside == m:
            for c in range(hist_width):
                counts[c] += hist[node, c]
        else:
            for i in range(m):
                # Branch-free: about half the points of a leaf counted here are inside, which
                # a branch would mispredict often.
                counts[np.int64(packed[base + k * m + i])] += int(human_sq[i] <= radius_sq)
        if not outside_full:
            for i in range(m):
                full_sq[i] = human_sq[i]
            _add_leaf_sq(packed, base, m, q, n_human, k, full_sq)
            for i in range(m):
                if full_sq[i] <= radius_sq and human_sq[i] <= radius_sq:
                    if n_full < capacity:
                        full[n_full] = rows[s + i]
                    n_full += 1
    if n_full <= capacity:
        sort_non_negative(full[:n_full], 0)
    for i in range(n_buffer):
        total = _add_row_sq(buffer_points, i, q, 0, n_human, 0.0)
        if total <= radius_sq:
            counts[buffer_codes[i]] += 1
            size += 1
            if _add_row_sq(buffer_points, i, q, n_human, k, total) <= radius_sq:
                if n_full < capacity:
                    full[n_full] = n_tree + i
                n_full += 1
    return counts, size, n_full


@njit(cache=True, nogil=True)
def unpack_tree(
    packed: np.ndarray, rows: np.ndarray, nodes: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """The tree's points (n, k) and codes (n,) back in original row order."""
    n = rows.size
    points = np.empty((n, k), dtype=np.float64)
    codes = np.empty(n, dtype=np.int64)
    for node in range(nodes.shape[0]):
        if nodes[node, 2] < 0:
            s = nodes[node, 0]
            m = nodes[node, 1] - s
            base = (k + 1) * s
            for i in range(m):
                row = rows[s + i]
                for j in range(k):
                    points[row, j] = packed[base + j * m + i]
                codes[row] = np.int64(packed[base + k * m + i])
    return points, codes


@njit(cache=True, nogil=True)
def query_full_ball(
    packed: np.ndarray,
    rows: np.ndarray,
    nodes: np.ndarray,
    boxes: np.ndarray,
    roots: np.ndarray,
    buffer_points: np.ndarray,
    n_buffer: int,
    q: np.ndarray,
    radius_sq: float,
    leaf_size: int,
    full: np.ndarray,
    positions: np.ndarray,
) -> int:
    """The number of samples within the ball in all coordinates, whose original rows go to
    ``full`` ascending when it has room for them all (as in :func:`query_ball`), and their
    positions in the walked arrays' order to ``positions`` (``full.size`` long; a buffered
    sample's position is its row).

    The arrays may hold several trees (a forest: one per group of samples, the groups'
    positions consecutive), walked one after the other from the nodes ``roots``; a single tree
    is ``roots = [0]``. Nodes are pruned by their box distance over all coordinates; a point's
    squared distance is summed in column order, so (adding non-negative terms never decreases
    a rounded sum) the members are exactly :func:`query_ball`'s full-space ones.
    """
    k = boxes.shape[2]
    n_tree = rows.size
    capacity = full.size
    n_full = 0
    full_sq = np.empty(leaf_size, dtype=np.float64)
    st_node = np.empty(_STACK_DEPTH, dtype=np.int64)
    for root in roots:
        st_node[0] = root
        top = 1
        while top > 0:
            top -= 1
            node = st_node[top]
            if _add_box_sq(boxes, node, q, 0, k, 0.0) > radius_sq:
                continue
            child = nodes[node, 2]
            if child >= 0:
                st_node[top] = child + 1
                st_node[top + 1] = child
                top += 2
                continue
            s = nodes[node, 0]
            m = nodes[node, 1] - s
            for i in range(m):
                full_sq[i] = 0.0
            _add_leaf_sq(packed, (k + 1) * s, m, q, 0, k, full_sq)
            for i in range(m):
                if full_sq[i] <= radius_sq:
                    if n_full < capacity:
                        # Row and position in one key (both < 2**31), so one sort by row
                        # carries the positions along.
                        full[n_full] = (rows[s + i] << 32) | (s + i)
                    n_full += 1
    if n_full <= capacity:
        # Rows are distinct: ordering by the row half of the keys orders them wholly.
        sort_non_negative(full[:n_full], 32)
        for i in range(n_full):
            positions[i] = full[i] & 0xFFFFFFFF
            full[i] = full[i] >> 32
    for i in range(n_buffer):
        if _add_row_sq(buffer_points, i, q, 0, k, 0.0) <= radius_sq:
            if n_full < capacity:
                full[n_full] = n_tree + i
                positions[n_full] = n_tree + i
            n_full += 1
    return n_full


@njit(cache=True, nogil=True)
def _heap_offer(
    heap_sq: np.ndarray, heap_rows: np.ndarray, size: int, dist_sq: float, row: int
) -> int:
    """Offer ``(dist_sq, row)`` to the max-heap of the ``heap_sq.size`` smallest keys (ordered
    by squared distance, then row) holding ``size`` keys; returns its new size."""
    capacity = heap_sq.size
    if size < capacity:
        i = size
        while i > 0:
            parent = (i - 1) // 2
            p_sq = heap_sq[parent]
            if dist_sq > p_sq or (dist_sq == p_sq and row > heap_rows[parent]):
                heap_sq[i] = p_sq
                heap_rows[i] = heap_rows[parent]
                i = parent
            else:
                break
        heap_sq[i] = dist_sq
        heap_rows[i] = row
        return size + 1
    top_sq = heap_sq[0]
    if dist_sq > top_sq or (dist_sq == top_sq and row >= heap_rows[0]):
        return size
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        c_sq = heap_sq[child]
        c_row = heap_rows[child]
        if child + 1 < size:
            o_sq = heap_sq[child + 1]
            o_row = heap_rows[child + 1]
            if o_sq > c_sq or (o_sq == c_sq and o_row > c_row):
                child += 1
                c_sq = o_sq
                c_row = o_row
        if c_sq > dist_sq or (c_sq == dist_sq and c_row > row):
            heap_sq[i] = c_sq
            heap_rows[i] = c_row
            i = child
        else:
            break
    heap_sq[i] = dist_sq
    heap_rows[i] = row
    return size


@njit(cache=True, nogil=True)
def query_knn(
    packed: np.ndarray,
    rows: np.ndarray,
    nodes: np.ndarray,
    boxes: np.ndarray,
    roots: np.ndarray,
    buffer_points: np.ndarray,
    n_buffer: int,
    q: np.ndarray,
    n_coords: int,
    k_nearest: int,
    leaf_size: int,
) -> np.ndarray:
    """Ascending original rows of the ``k_nearest`` samples (all, if fewer) nearest ``q`` in
    the first ``n_coords`` coordinates: the first by (squared distance summed in column order,
    row), buffer rows numbered from the tree's size on.

    A depth-first walk, nearer child first, keeps the best keys in a bounded max-heap. A node is
    skipped only when its box's squared distance is ``>`` the worst kept one once the heap is
    full: every point in it then has a larger sum (monotone rounding) and so a larger key; a
    box merely equal to it may hold an equally distant point of a lower row, which would win.
    A forest (see :func:`query_full_ball`) is walked tree by tree, the nearest root box first.
    """
    n_tree = rows.size
    k = boxes.shape[2]
    capacity = min(k_nearest, n_tree + n_buffer)
    heap_sq = np.empty(capacity, dtype=np.float64)
    heap_rows = np.empty(capacity, dtype=np.int64)
    size = 0
    dist_sq = np.empty(leaf_size, dtype=np.float64)
    # Each expansion pops one entry and pushes two, so the stack holds at most depth + 1.
    st_node = np.empty(_STACK_DEPTH, dtype=np.int64)
    st_bound = np.empty(_STACK_DEPTH, dtype=np.float64)
    root_bound = np.empty(roots.size, dtype=np.float64)
    for t in range(roots.size):
        root_bound[t] = _add_box_sq(boxes, roots[t], q, 0, n_coords, 0.0)
    for t in np.argsort(root_bound, kind="mergesort"):
        st_node[0] = roots[t]
        st_bound[0] = root_bound[t]
        top = 1
        while top > 0:
            top -= 1
            node = st_node[top]
            if size == capacity and st_bound[top] > heap_sq[0]:
                continue
            child = nodes[node, 2]
            if child >= 0:
                left = _add_box_sq(boxes, child, q, 0, n_coords, 0.0)
                right = _add_box_sq(boxes, child + 1, q, 0, n_coords, 0.0)
                if left <= right:
                    near_node, near_bound, far_node, far_bound = child, left, child + 1, right
                else:
                    near_node, near_bound, far_node, far_bound = child + 1, right, child, left
                # The farther child goes below, so the nearer one is walked first.
                if not (size == capacity and far_bound > heap_sq[0]):
                    st_node[top] = far_node
                    st_bound[top] = far_bound
                    top += 1
                if not (size == capacity and near_bound > heap_sq[0]):
                    st_node[top] = near_node
                    st_bound[top] = near_bound
                    top += 1
                continue
            s = nodes[node, 0]
            m = nodes[node, 1] - s
            for i in range(m):
                dist_sq[i] = 0.0
            _add_leaf_sq(packed, (k + 1) * s, m, q, 0, n_coords, dist_sq)
            for i in range(m):
                if size < capacity or dist_sq[i] <= heap_sq[0]:
                    size = _heap_offer(heap_sq, heap_rows, size, dist_sq[i], rows[s + i])
    for i in range(n_buffer):
        total = _add_row_sq(buffer_points, i, q, 0, n_coords, 0.0)
        if size < capacity or total <= heap_sq[0]:
            size = _heap_offer(heap_sq, heap_rows, size, total, n_tree + i)
    out = heap_rows[:size].copy()
    out.sort()
    return out
