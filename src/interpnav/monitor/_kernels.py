"""numba kernels of the monitor's fast path (imported lazily: this module imports numba).

``grow`` follows scikit-learn 1.9's ``DepthFirstTreeBuilder`` + ``BestSplitter`` + ``Gini`` line by
line for unit sample weights; ``grow_weighted`` does so for any non-negative weights, down to the
order every float sum is accumulated in (``simultaneous_sort`` is scikit-learn's introsort); see
:mod:`interpnav.monitor.fast_cart` for what is reproduced.
``split_ball`` filters candidate samples into the correction set and the local set in one pass
(see :func:`interpnav.monitor.neighbourhood.split_ball`, whose numpy form it equals).
"""

from typing import Any

import numpy as np
from numba import njit

_FEATURE_THRESHOLD = np.float32(1e-7)
_EPSILON = np.finfo(np.float64).eps
_MASK = 0xFFFFFFFF
_RAND_R_MAX = 2147483647


@njit(cache=True, nogil=True)
def repeated_sum(value: float, n: int) -> float:
    """``value`` added to 0.0 ``n`` times, in order (no fastmath: LLVM keeps the order)."""
    total = 0.0
    for _ in range(n):
        total += value
    return total


@njit(cache=True, nogil=True)
def _gini(c0: float, c1: float, w: float) -> float:
    sq = 0.0
    sq += c0 * c0
    sq += c1 * c1
    return 1.0 - sq / (w * w)


@njit(cache=True, nogil=True)
def _add_node(
    nodes: np.ndarray,
    class_fractions: np.ndarray,
    node: int,
    parent: int,
    is_left: bool,
    node_impurity: float,
    n_samples: int,
    weighted_n_node_samples: float,
    c0: float,
    c1: float,
) -> None:
    # Tree._add_node (as a leaf; a split overwrites feature, threshold and missing side) and
    # node_value: scikit-learn 1.9 stores the class weights as fractions of the node weight.
    nodes[node]["left_child"] = -1
    nodes[node]["right_child"] = -1
    nodes[node]["feature"] = -2
    nodes[node]["threshold"] = -2.0
    nodes[node]["impurity"] = node_impurity
    nodes[node]["n_node_samples"] = n_samples
    nodes[node]["weighted_n_node_samples"] = weighted_n_node_samples
    nodes[node]["missing_go_to_left"] = 0
    class_fractions[node, 0, 0] = c0 / weighted_n_node_samples
    class_fractions[node, 0, 1] = c1 / weighted_n_node_samples
    if parent >= 0:
        if is_left:
            nodes[parent]["left_child"] = node
        else:
            nodes[parent]["right_child"] = node


# ---------------------------------------------------------- shared by grow and grow_weighted
# The depth-first stack of nodes still to split (scikit-learn's ``StackRecord``s): one int row
# ``(start, end, depth, parent, is_left, n_constant_features)`` and one impurity per record.
_START, _END, _DEPTH, _PARENT, _IS_LEFT, _N_CONST = range(6)


@njit(cache=True, nogil=True, inline="always")
def _new_stack(capacity: int) -> tuple[np.ndarray, np.ndarray]:
    """An empty stack of ``capacity`` records: their int fields and their impurities."""
    return np.empty((capacity, 6), dtype=np.int64), np.empty(capacity, dtype=np.float64)


@njit(cache=True, nogil=True, inline="always")
def _push(
    records: np.ndarray,
    impurities: np.ndarray,
    top: int,
    start: int,
    end: int,
    depth: int,
    parent: int,
    is_left: bool,
    impurity: float,
    n_constant_features: int,
) -> int:
    """Push one record onto the stack; the new height."""
    records[top, _START] = start
    records[top, _END] = end
    records[top, _DEPTH] = depth
    records[top, _PARENT] = parent
    records[top, _IS_LEFT] = is_left
    records[top, _N_CONST] = n_constant_features
    impurities[top] = impurity
    return top + 1


@njit(cache=True, nogil=True, inline="always")
def _push_children(
    records: np.ndarray,
    impurities: np.ndarray,
    top: int,
    node: int,
    start: int,
    split: int,
    end: int,
    depth: int,
    impurity_left: float,
    impurity_right: float,
    n_constant_features: int,
) -> int:
    """Push the right child ``[split, end)``, then the left ``[start, split)`` (popped first:
    scikit-learn builds depth first, left first); the new height."""
    top = _push(
        records,
        impurities,
        top,
        split,
        end,
        depth + 1,
        node,
        False,
        impurity_right,
        n_constant_features,
    )
    return _push(
        records,
        impurities,
        top,
        start,
        split,
        depth + 1,
        node,
        True,
        impurity_left,
        n_constant_features,
    )


@njit(cache=True, nogil=True, inline="always")
def _rand_r(state: int) -> tuple[int, int]:
    """scikit-learn's ``our_rand_r`` (xorshift): the next state and its draw."""
    if state == 0:
        state = 1
    state ^= (state << 13) & _MASK
    state ^= state >> 17
    state ^= (state << 5) & _MASK
    return state, state % (_RAND_R_MAX + 1)


@njit(cache=True, nogil=True, inline="always")
def _swap_features(features: np.ndarray, i: int, j: int) -> None:
    tmp = features[i]
    features[i] = features[j]
    features[j] = tmp


@njit(cache=True, nogil=True, inline="always")
def _split_node(
    nodes: np.ndarray, node: int, feature: int, threshold: float, go_left: bool
) -> None:
    """Turn the leaf ``node`` into a split (scikit-learn's ``_add_node`` for a split)."""
    nodes[node]["feature"] = feature
    nodes[node]["threshold"] = threshold
    nodes[node]["missing_go_to_left"] = go_left


@njit(cache=True, nogil=True, inline="always")
def _keep_constants(
    features: np.ndarray, constant_features: np.ndarray, n_known: int, n_total: int
) -> None:
    """scikit-learn's constant-feature bookkeeping after a node's search: the known constants
    go back to the front, the newly found ones are remembered for the children."""
    for k in range(n_known):
        features[k] = constant_features[k]
    for k in range(n_known, n_total):
        constant_features[k] = features[k]


@njit(cache=True, nogil=True)
def radix_argsort(
    keys: np.ndarray, out: np.ndarray, spare_keys: np.ndarray, spare_samples: np.ndarray
) -> None:
    """``out[:] = np.argsort(keys, kind="stable")`` for uint32 ``keys`` (n,): least significant
    byte first, counting sort per byte, a byte every key shares skipped. ``keys`` is overwritten;
    ``spare_keys`` and ``spare_samples`` are scratch of the same length."""
    n = keys.size
    for i in range(n):
        out[i] = i
    if n == 0:
        return
    counts = np.empty(256, dtype=np.int64)
    source_keys, source_samples = keys, out
    target_keys, target_samples = spare_keys, spare_samples
    in_out = True
    for shift in range(0, 32, 8):
        for b in range(256):
            counts[b] = 0
        for i in range(n):
            counts[(source_keys[i] >> shift) & 0xFF] += 1
        if counts[(source_keys[0] >> shift) & 0xFF] == n:
            continue
        total = 0
        for b in range(256):
            c = counts[b]
            counts[b] = total
            total += c
        for i in range(n):
            key = source_keys[i]
            b = (key >> shift) & 0xFF
            position = counts[b]
            counts[b] = position + 1
            target_keys[position] = key
            target_samples[position] = source_samples[i]
        source_keys, target_keys = target_keys, source_keys
        source_samples, target_samples = target_samples, source_samples
        in_out = not in_out
    if not in_out:
        for i in range(n):
            out[i] = source_samples[i]


#: Most distinct values a feature may take to be sorted by :func:`few_values_argsort`.
_FEW_VALUES = 8


@njit(cache=True, nogil=True)
def few_values_argsort(keys: np.ndarray, out: np.ndarray) -> bool:
    """``out[:] = np.argsort(keys, kind="stable")`` when the uint32 ``keys`` (n,) take at
    most ``_FEW_VALUES`` distinct values (returns True), else False with ``out`` unspecified.

    A local set's ``v_r`` and ``lane`` take a few grid values: one counting pass sorts them,
    where the radix sort made three or four (~9 us a feature at ~400 samples).
    """
    n = keys.size
    distinct = np.empty(_FEW_VALUES, dtype=np.uint32)
    n_distinct = 0
    for i in range(n):
        key = keys[i]
        found = False
        for d in range(n_distinct):
            if distinct[d] == key:
                found = True
                break
        if not found:
            if n_distinct == _FEW_VALUES:
                return False
            # Insertion keeps the distinct values ascending.
            d = n_distinct
            while d > 0 and distinct[d - 1] > key:
                distinct[d] = distinct[d - 1]
                d -= 1
            distinct[d] = key
            n_distinct += 1
    starts = np.zeros(_FEW_VALUES + 1, dtype=np.int64)
    for i in range(n):
        d = 0
        while distinct[d] != keys[i]:
            d += 1
        starts[d + 1] += 1
    for d in range(n_distinct):
        starts[d + 1] += starts[d]
    for i in range(n):
        d = 0
        while distinct[d] != keys[i]:
            d += 1
        out[starts[d]] = i
        starts[d] += 1
    return True


@njit(cache=True, nogil=True)
def grow(
    x: np.ndarray,
    y: np.ndarray,
    max_depth: int,
    min_samples_leaf: int,
    rand_state: int,
    nodes: np.ndarray,
    class_fractions: np.ndarray,
) -> tuple[int, int]:
    n, n_features = x.shape
    capacity = 2 * n + 1

    # Every feature's sample order is sorted once; a split partitions each of them stably, so
    # every node's samples sit at [start, end) of every row, sorted by that row's feature.
    order = np.empty((n_features, n), dtype=np.int64)
    # Order-preserving bits of each float32 value, sorted stably (ties by sample, which cannot
    # matter, see fast_cart) by a byte-wise radix sort: ~1.5x faster than sorting
    # (bits, sample) keys with np.sort at local-set sizes, where the sort is half the fit.
    bits = x.view(np.uint32)
    keys = np.empty(n, dtype=np.uint32)
    spare_keys = np.empty(n, dtype=np.uint32)
    spare_samples = np.empty(n, dtype=np.int64)
    sorted_samples = np.empty(n, dtype=np.int64)
    for f in range(n_features):
        for i in range(n):
            b = bits[i, f]
            if b & np.uint32(0x80000000):
                b = b ^ np.uint32(0xFFFFFFFF)
            else:
                b = b | np.uint32(0x80000000)
            keys[i] = b
        if not few_values_argsort(keys, sorted_samples):
            radix_argsort(keys, sorted_samples, spare_keys, spare_samples)
        for i in range(n):
            order[f, i] = sorted_samples[i]
    scratch = np.empty(n, dtype=np.int64)
    values = np.empty(n, dtype=np.float32)
    goes_left = np.zeros(n, dtype=np.bool_)
    features = np.arange(n_features)
    constant_features = np.empty(n_features, dtype=np.int64)

    records, impurities = _new_stack(capacity)
    top = _push(records, impurities, 0, 0, n, 0, -1, False, np.inf, 0)

    state = rand_state
    node_count = 0
    max_depth_seen = 0
    first = True
    while top > 0:
        top -= 1
        start = records[top, _START]
        end = records[top, _END]
        depth = records[top, _DEPTH]
        parent = records[top, _PARENT]
        is_left = records[top, _IS_LEFT] != 0
        node_impurity = impurities[top]
        n_known_constants = records[top, _N_CONST]
        n_samples = end - start

        c0 = 0.0
        c1 = 0.0
        for p in range(start, end):
            if y[order[0, p]]:
                c1 += 1.0
            else:
                c0 += 1.0
        w = c0 + c1
        is_leaf = depth >= max_depth or n_samples < 2 or n_samples < 2 * min_samples_leaf
        if first:
            node_impurity = _gini(c0, c1, w)
            first = False
        is_leaf = is_leaf or node_impurity <= _EPSILON

        best_pos = end
        best_feature = 0
        best_threshold = 0.0
        best_go_left = False
        impurity_left = np.inf
        impurity_right = np.inf
        n_total_constants = n_known_constants
        if not is_leaf:
            best_proxy = -np.inf
            f_i = n_features
            n_visited = 0
            n_found_constants = 0
            n_drawn_constants = 0
            while f_i > n_total_constants and (
                n_visited < n_features or n_visited <= n_found_constants + n_drawn_constants
            ):
                n_visited += 1
                state, draw = _rand_r(state)
                f_j = n_drawn_constants + draw % (f_i - n_found_constants - n_drawn_constants)
                if f_j < n_known_constants:
                    _swap_features(features, n_drawn_constants, f_j)
                    n_drawn_constants += 1
                    continue
                f_j += n_found_constants
                current = features[f_j]
                for p in range(start, end):
                    values[p] = x[order[current, p], current]
                if values[end - 1] <= values[start] + _FEATURE_THRESHOLD:
                    _swap_features(features, f_j, n_total_constants)
                    n_found_constants += 1
                    n_total_constants += 1
                    continue
                f_i -= 1
                _swap_features(features, f_i, f_j)

                l0 = 0.0
                l1 = 0.0
                p = start
                moved = start
                while p < end:
                    p += 1
                    while p < end and values[p] <= values[p - 1] + _FEATURE_THRESHOLD:
                        p += 1
                    p_prev = p - 1
                    if p == end:
                        continue
                    n_left = p - start
                    n_right = end - p
                    if n_left < min_samples_leaf or n_right < min_samples_leaf:
                        continue
                    while moved < p:
                        if y[order[current, moved]]:
                            l1 += 1.0
                        else:
                            l0 += 1.0
                        moved += 1
                    wl = l0 + l1
                    r0 = c0 - l0
                    r1 = c1 - l1
                    wr = w - wl
                    proxy = -wr * _gini(r0, r1, wr) - wl * _gini(l0, l1, wl)
                    if proxy > best_proxy:
                        best_proxy = proxy
                        best_threshold = (
                            np.float64(values[p_prev]) / 2.0 + np.float64(values[p]) / 2.0
                        )
                        best_go_left = n_left > n_right
                        best_pos = p
                        best_feature = current

            if best_pos < end:
                # Left: value <= threshold, in float64 like scikit-learn's partitioner.
                l0 = 0.0
                l1 = 0.0
                for p in range(start, end):
                    s = order[0, p]
                    left_side = np.float64(x[s, best_feature]) <= best_threshold
                    goes_left[s] = left_side
                    if left_side:
                        if y[s]:
                            l1 += 1.0
                        else:
                            l0 += 1.0
                for f in range(n_features):
                    k_left = start
                    k_right = 0
                    for p in range(start, end):
                        s = order[f, p]
                        if goes_left[s]:
                            order[f, k_left] = s
                            k_left += 1
                        else:
                            scratch[k_right] = s
                            k_right += 1
                    for k in range(k_right):
                        order[f, k_left + k] = scratch[k]
                wl = l0 + l1
                wr = w - wl
                impurity_left = _gini(l0, l1, wl)
                impurity_right = _gini(c0 - l0, c1 - l1, wr)
                improvement = (w / n) * (
                    node_impurity - wr / w * impurity_right - wl / w * impurity_left
                )
            else:
                improvement = -np.inf
            _keep_constants(features, constant_features, n_known_constants, n_total_constants)
            is_leaf = best_pos >= end or improvement + _EPSILON < 0.0

        node = node_count
        node_count += 1
        _add_node(
            nodes, class_fractions, node, parent, is_left, node_impurity, n_samples, w, c0, c1
        )
        if not is_leaf:
            _split_node(nodes, node, best_feature, best_threshold, best_go_left)
            top = _push_children(
                records,
                impurities,
                top,
                node,
                start,
                best_pos,
                end,
                depth,
                impurity_left,
                impurity_right,
                n_total_constants,
            )
        if depth > max_depth_seen:
            max_depth_seen = depth
    return node_count, max_depth_seen


@njit(cache=True, nogil=True, error_model="numpy")
def _gini_ieee(c0: float, c1: float, w: float) -> float:
    # _gini with C's IEEE division: a child whose weight rounds to 0 gets NaN, as in
    # scikit-learn, where numba's default would raise ZeroDivisionError.
    sq = 0.0
    sq += c0 * c0
    sq += c1 * c1
    return 1.0 - sq / (w * w)


@njit(cache=True, nogil=True)
def _swap(values: np.ndarray, samples: np.ndarray, i: int, j: int) -> None:
    values[i], values[j] = values[j], values[i]
    samples[i], samples[j] = samples[j], samples[i]


@njit(cache=True, nogil=True)
def _median3(values: np.ndarray, lo: int, n: int) -> Any:
    a = values[lo]
    b = values[lo + n // 2]
    c = values[lo + n - 1]
    if a < b:
        if b < c:
            return b
        if a < c:
            return c
        return a
    if b < c:
        if a < c:
            return a
        return c
    return b


@njit(cache=True, nogil=True)
def _insertion_sort(values: np.ndarray, samples: np.ndarray, lo: int, n: int) -> None:
    for i in range(1, n):
        value = values[lo + i]
        sample = samples[lo + i]
        j = i
        while j > 0 and values[lo + j - 1] > value:
            values[lo + j] = values[lo + j - 1]
            samples[lo + j] = samples[lo + j - 1]
            j -= 1
        values[lo + j] = value
        samples[lo + j] = sample


@njit(cache=True, nogil=True)
def _sift_down(values: np.ndarray, samples: np.ndarray, lo: int, start: int, end: int) -> None:
    root = start
    while True:
        child = root * 2 + 1
        largest = root
        if child < end and values[lo + largest] < values[lo + child]:
            largest = child
        if child + 1 < end and values[lo + largest] < values[lo + child + 1]:
            largest = child + 1
        if largest == root:
            return
        _swap(values, samples, lo + root, lo + largest)
        root = largest


@njit(cache=True, nogil=True)
def _heapsort(values: np.ndarray, samples: np.ndarray, lo: int, n: int) -> None:
    start = (n - 2) // 2
    while True:
        _sift_down(values, samples, lo, start, n)
        if start == 0:
            break
        start -= 1
    end = n - 1
    while end > 0:
        _swap(values, samples, lo, lo + end)
        _sift_down(values, samples, lo, 0, end)
        end -= 1


@njit(cache=True, nogil=True)
def simultaneous_sort(
    values: np.ndarray, samples: np.ndarray, lo: int, n: int, pending: np.ndarray
) -> int:
    """scikit-learn's ``simultaneous_sort(..., use_three_way_partition=True)`` of
    ``values[lo:lo + n]`` and ``samples[lo:lo + n]``, permutation and all.

    Introsort: median-of-3 pivot, 3-way partition, heapsort once the depth budget
    ``2 * floor(log2 n)`` is spent, insertion sort below 16 elements. scikit-learn recurses into
    the left part and loops on the right; the parts are disjoint, so an explicit stack
    (``pending``, shape (>= n + 1, 3)) visits them in another order to the same result. Returns
    the number of heapsorts run (for tests: that path is otherwise hard to see).
    """
    if n == 0:
        return 0
    depth_budget = 0
    size = n
    while size > 1:  # floor(log2 n), exactly as <intp_t>log2(n) for n < 2**53
        size >>= 1
        depth_budget += 1
    n_heapsorts = 0
    pending[0, 0] = lo
    pending[0, 1] = n
    pending[0, 2] = 2 * depth_budget
    top = 1
    while top > 0:
        top -= 1
        part_lo = pending[top, 0]
        part_n = pending[top, 1]
        budget = pending[top, 2]
        heapsorted = False
        while part_n > 15:
            if budget <= 0:
                _heapsort(values, samples, part_lo, part_n)
                n_heapsorts += 1
                heapsorted = True
                break
            budget -= 1
            pivot = _median3(values, part_lo, part_n)
            i = 0
            below = 0
            above = part_n
            while i < above:
                if values[part_lo + i] < pivot:
                    _swap(values, samples, part_lo + i, part_lo + below)
                    i += 1
                    below += 1
                elif values[part_lo + i] > pivot:
                    above -= 1
                    _swap(values, samples, part_lo + i, part_lo + above)
                else:
                    i += 1
            pending[top, 0] = part_lo
            pending[top, 1] = below
            pending[top, 2] = budget
            top += 1
            part_lo += above
            part_n -= above
        if not heapsorted:
            _insertion_sort(values, samples, part_lo, part_n)
    return n_heapsorts


@njit(cache=True, nogil=True, inline="always")
def _add_to_left(
    samples: np.ndarray,
    y: np.ndarray,
    sample_weight: np.ndarray,
    sums: np.ndarray,
    node_sums: np.ndarray,
    pos: int,
    new_pos: int,
    end: int,
) -> None:
    # scikit-learn's ClassificationCriterion.update: sums = (left class 0, left class 1, left
    # weight) for samples[start:pos] become those of samples[start:new_pos], walking forward
    # from pos or, when that is shorter, backward from end after a reverse reset. The
    # direction decides the rounding of every sum, so it is reproduced.
    if new_pos - pos <= end - new_pos:
        for p in range(pos, new_pos):
            i = samples[p]
            w = sample_weight[i]
            if y[i]:
                sums[1] += w
            else:
                sums[0] += w
            sums[2] += w
    else:
        sums[0] = node_sums[0]
        sums[1] = node_sums[1]
        sums[2] = node_sums[2]
        for p in range(end - 1, new_pos - 1, -1):
            i = samples[p]
            w = sample_weight[i]
            if y[i]:
                sums[1] -= w
            else:
                sums[0] -= w
            sums[2] -= w


@njit(cache=True, nogil=True, error_model="numpy")
def grow_weighted(
    x: np.ndarray,
    y: np.ndarray,
    sample_weight: np.ndarray,
    max_depth: int,
    min_samples_leaf: int,
    min_weight_leaf: float,
    rand_state: int,
    nodes: np.ndarray,
    class_fractions: np.ndarray,
) -> tuple[int, int]:
    """Grow scikit-learn's weighted Gini tree into ``nodes`` / ``class_fractions``.

    ``x`` (n, f) float32, ``y`` (n,) bool, ``sample_weight`` (n,) float64 >= 0 with a positive
    one; ``nodes`` (>= 2 n + 1,) of scikit-learn's node dtype and ``class_fractions``
    (>= 2 n + 1, 1, 2) float64 receive the nodes in scikit-learn's order. Returns
    ``(node_count, max_depth_seen)``.
    """
    n_rows, n_features = x.shape
    # scikit-learn's Splitter.init: only samples of non-zero weight take part, the total weight
    # counts all of them, summed in row order.
    samples = np.empty(n_rows, dtype=np.int64)
    n = 0
    weighted_n_samples = 0.0
    for i in range(n_rows):
        if sample_weight[i] != 0.0:
            samples[n] = i
            n += 1
        weighted_n_samples += sample_weight[i]

    capacity = 2 * n + 1

    # scikit-learn sorts samples[start:end] in place for every feature it visits and then
    # partitions the last order it sorted; every sum below walks this array in that order.
    values = np.empty(n_rows, dtype=np.float32)
    pending = np.empty((n + 1, 3), dtype=np.int64)
    features = np.arange(n_features)
    constant_features = np.empty(n_features, dtype=np.int64)
    node_sums = np.empty(3, dtype=np.float64)
    left_sums = np.empty(3, dtype=np.float64)

    records, impurities = _new_stack(capacity)
    top = _push(records, impurities, 0, 0, n, 0, -1, False, np.inf, 0)

    state = rand_state
    node_count = 0
    max_depth_seen = 0
    first = True
    while top > 0:
        top -= 1
        start = records[top, _START]
        end = records[top, _END]
        depth = records[top, _DEPTH]
        parent = records[top, _PARENT]
        is_left = records[top, _IS_LEFT] != 0
        node_impurity = impurities[top]
        n_known_constants = records[top, _N_CONST]
        n_samples = end - start

        # Criterion.init: class weights and node weight, summed separately in sample order.
        c0 = 0.0
        c1 = 0.0
        wn = 0.0
        for p in range(start, end):
            i = samples[p]
            w = sample_weight[i]
            if y[i]:
                c1 += w
            else:
                c0 += w
            wn += w
        node_sums[0] = c0
        node_sums[1] = c1
        node_sums[2] = wn
        is_leaf = (
            depth >= max_depth
            or n_samples < 2
            or n_samples < 2 * min_samples_leaf
            or wn < 2.0 * min_weight_leaf
        )
        if first:
            node_impurity = _gini_ieee(c0, c1, wn)
            first = False
        is_leaf = is_leaf or node_impurity <= _EPSILON

        best_pos = end
        best_feature = 0
        best_threshold = 0.0
        best_go_left = False
        impurity_left = np.inf
        impurity_right = np.inf
        n_total_constants = n_known_constants
        if not is_leaf:
            best_proxy = -np.inf
            f_i = n_features
            n_visited = 0
            n_found_constants = 0
            n_drawn_constants = 0
            while f_i > n_total_constants and (
                n_visited < n_features or n_visited <= n_found_constants + n_drawn_constants
            ):
                n_visited += 1
                state, draw = _rand_r(state)
                f_j = n_drawn_constants + draw % (f_i - n_found_constants - n_drawn_constants)
                if f_j < n_known_constants:
                    _swap_features(features, n_drawn_constants, f_j)
                    n_drawn_constants += 1
                    continue
                f_j += n_found_constants
                current = features[f_j]
                for p in range(start, end):
                    values[p] = x[samples[p], current]
                simultaneous_sort(values, samples, start, n_samples, pending)
                if values[end - 1] <= values[start] + _FEATURE_THRESHOLD:
                    _swap_features(features, f_j, n_total_constants)
                    n_found_constants += 1
                    n_total_constants += 1
                    continue
                f_i -= 1
                _swap_features(features, f_i, f_j)

                left_sums[0] = 0.0
                left_sums[1] = 0.0
                left_sums[2] = 0.0
                pos = start
                p = start
                while p < end:
                    p += 1
                    while p < end and values[p] <= values[p - 1] + _FEATURE_THRESHOLD:
                        p += 1
                    p_prev = p - 1
                    if p == end:
                        continue
                    n_left = p - start
                    n_right = end - p
                    if n_left < min_samples_leaf or n_right < min_samples_leaf:
                        continue
                    _add_to_left(samples, y, sample_weight, left_sums, node_sums, pos, p, end)
                    pos = p
                    wl = left_sums[2]
                    wr = wn - wl
                    if wl < min_weight_leaf or wr < min_weight_leaf:
                        continue
                    l0 = left_sums[0]
                    l1 = left_sums[1]
                    proxy = -wr * _gini_ieee(c0 - l0, c1 - l1, wr) - wl * _gini_ieee(l0, l1, wl)
                    if proxy > best_proxy:
                        best_proxy = proxy
                        best_threshold = (
                            np.float64(values[p_prev]) / 2.0 + np.float64(values[p]) / 2.0
                        )
                        best_go_left = n_left > n_right
                        best_pos = p
                        best_feature = current

            if best_pos < end:
                # DensePartitioner.partition_samples_final: value <= threshold (in float64)
                # goes left, by swaps from both ends (not stable: the children inherit it).
                lo = start
                hi = end
                while lo < hi:
                    if np.float64(x[samples[lo], best_feature]) <= best_threshold:
                        lo += 1
                    else:
                        hi -= 1
                        tmp = samples[lo]
                        samples[lo] = samples[hi]
                        samples[hi] = tmp
                left_sums[0] = 0.0
                left_sums[1] = 0.0
                left_sums[2] = 0.0
                _add_to_left(samples, y, sample_weight, left_sums, node_sums, start, best_pos, end)
                wl = left_sums[2]
                wr = wn - wl
                l0 = left_sums[0]
                l1 = left_sums[1]
                impurity_left = _gini_ieee(l0, l1, wl)
                impurity_right = _gini_ieee(c0 - l0, c1 - l1, wr)
                improvement = (wn / weighted_n_samples) * (
                    node_impurity - wr / wn * impurity_right - wl / wn * impurity_left
                )
            else:
                improvement = -np.inf
            _keep_constants(features, constant_features, n_known_constants, n_total_constants)
            is_leaf = best_pos >= end or improvement + _EPSILON < 0.0

        node = node_count
        node_count += 1
        _add_node(
            nodes, class_fractions, node, parent, is_left, node_impurity, n_samples, wn, c0, c1
        )
        if not is_leaf:
            _split_node(nodes, node, best_feature, best_threshold, best_go_left)
            top = _push_children(
                records,
                impurities,
                top,
                node,
                start,
                best_pos,
                end,
                depth,
                impurity_left,
                impurity_right,
                n_total_constants,
            )
        if depth > max_depth_seen:
            max_depth_seen = depth
    return node_count, max_depth_seen


@njit(cache=True, nogil=True)
def split_ball(
    points: np.ndarray, candidates: np.ndarray, query: np.ndarray, n_human: int, radius_sq: float
) -> tuple[np.ndarray, np.ndarray]:
    n_out_c = 0
    n_out_h = 0
    out_c = np.empty(candidates.size, dtype=np.int64)
    out_h = np.empty(candidates.size, dtype=np.int64)
    n_dim = points.shape[1]
    for k in range(candidates.size):
        i = candidates[k]
        total = 0.0
        for j in range(n_human):
            diff = points[i, j] - query[j]
            total += diff * diff
        if total <= radius_sq:
            out_c[n_out_c] = i
            n_out_c += 1
            for j in range(n_human, n_dim):
                diff = points[i, j] - query[j]
                total += diff * diff
            if total <= radius_sq:
                out_h[n_out_h] = i
                n_out_h += 1
    return out_c[:n_out_c].copy(), out_h[:n_out_h].copy()


@njit(cache=True, nogil=True)
def gather_rows(
    walk_x: np.ndarray,
    walk_y: np.ndarray,
    all_x: np.ndarray,
    all_y: np.ndarray,
    rows: np.ndarray,
    positions: np.ndarray,
    n_walk: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Attributes (m, k) and labels (m,) of the samples ``rows`` (m,), and how many are
    labelled True: row ``i`` is ``walk_x[positions[i]]`` when ``rows[i] < n_walk`` (copies in
    an index's walk order), else ``all_x[rows[i]]``."""
    m = rows.size
    k = all_x.shape[1]
    x = np.empty((m, k), dtype=np.float64)
    y = np.empty(m, dtype=np.bool_)
    n_true = 0
    for i in range(m):
        row = rows[i]
        if row < n_walk:
            source = positions[i]
            for j in range(k):
                x[i, j] = walk_x[source, j]
            y[i] = walk_y[source]
        else:
            for j in range(k):
                x[i, j] = all_x[row, j]
            y[i] = all_y[row]
        n_true += y[i]
    return x, y, n_true


@njit(cache=True, nogil=True)
def node_tables(
    nodes: np.ndarray, class_fractions: np.ndarray, node_count: int
) -> tuple[np.ndarray, np.ndarray]:
    """The first ``node_count`` node records and class fractions as two plain tables, every
    field as it was: per node ``(left_child, right_child, feature, n_node_samples,
    missing_go_to_left)`` (n_nodes, 5) and ``(threshold, fraction of class False, of class
    True, impurity, weighted_n_node_samples)`` (n_nodes, 5). (Structured arrays cost ~6 us to
    copy and ~1 us a field view from Python; these are the rule arrays' columns directly.)"""
    links = np.empty((node_count, 5), dtype=np.int64)
    numbers = np.empty((node_count, 5), dtype=np.float64)
    for node in range(node_count):
        links[node, 0] = nodes[node]["left_child"]
        links[node, 1] = nodes[node]["right_child"]
        links[node, 2] = nodes[node]["feature"]
        links[node, 3] = nodes[node]["n_node_samples"]
        links[node, 4] = nodes[node]["missing_go_to_left"]
        numbers[node, 0] = nodes[node]["threshold"]
        numbers[node, 1] = class_fractions[node, 0, 0]
        numbers[node, 2] = class_fractions[node, 0, 1]
        numbers[node, 3] = nodes[node]["impurity"]
        numbers[node, 4] = nodes[node]["weighted_n_node_samples"]
    return links, numbers


@njit(cache=True, nogil=True)
def fit_local_tree(
    walk_x: np.ndarray,
    walk_y: np.ndarray,
    all_x: np.ndarray,
    all_y: np.ndarray,
    rows: np.ndarray,
    positions: np.ndarray,
    n_walk: int,
    max_depth: int,
    min_samples_leaf: int,
    rand_state: int,
    nodes: np.ndarray,
    class_fractions: np.ndarray,
    query: np.ndarray,
) -> tuple[Any, ...]:
    """A local set's rows (as :func:`gather_rows`) and, when it holds both classes, its tree
    (as :func:`grow`, into ``nodes`` and ``class_fractions``, at least ``2 m + 1`` long) with
    the leaf of ``query`` (k,), the observation (rounded to float32 as scikit-learn does).

    Returns the attributes (m, k), labels (m,), the number labelled True, the node count
    (0: one class, no tree), the depth reached, the tree as two plain tables (see
    :func:`node_tables`), the query's root-to-leaf path (n_path,) and its leaf's box, one
    row ``(column, lower, upper)`` per tested column in the order first tested (as
    :func:`interpnav.monitor.rules.leaf_rule`).
    """
    x, y, n_true = gather_rows(walk_x, walk_y, all_x, all_y, rows, positions, n_walk)
    m, k = x.shape
    node_count = 0
    depth = 0
    if 0 < n_true < m:
        x32 = np.empty((m, k), dtype=np.float32)
        for i in range(m):
            for j in range(k):
                x32[i, j] = x[i, j]
        node_count, depth = grow(
            x32, y, max_depth, min_samples_leaf, rand_state, nodes, class_fractions
        )
    links, numbers = node_tables(nodes, class_fractions, node_count)
    path = np.empty(depth + 1 if node_count else 0, dtype=np.int64)
    box = np.empty((depth if node_count else 0, 3), dtype=np.float64)
    n_path = 0
    n_box = 0
    if node_count:
        node = 0
        path[0] = 0
        n_path = 1
        while links[node, 0] != -1:
            column = links[node, 2]
            cut = numbers[node, 0]
            row = -1
            for b in range(n_box):
                if box[b, 0] == column:
                    row = b
                    break
            if row < 0:
                row = n_box
                box[row, 0] = column
                box[row, 1] = -np.inf
                box[row, 2] = np.inf
                n_box += 1
            # Rounded to float32 first, as scikit-learn's trees see their input.
            if np.float64(np.float32(query[column])) <= cut:
                node = links[node, 0]
                box[row, 2] = min(box[row, 2], cut)
            else:
                node = links[node, 1]
                box[row, 1] = max(box[row, 1], cut)
            path[n_path] = node
            n_path += 1
    return x, y, n_true, node_count, depth, links, numbers, path[:n_path], box[:n_box]
