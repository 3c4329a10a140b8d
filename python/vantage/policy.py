"""The learned policy in numpy: the same file and the same arithmetic as
``actors/episode/src/policy.rs``, so it chooses the same direction for the
same HAF state, bit for bit.

The file (``policies/default.json``) standardises the state values,
projects them (PCA then LDA as one matrix) and scores each of the 8
directions linearly; with the encoder's gains (60 numbers), each
direction's score adds ``gain_weight`` times its own gain (the numbers
after the 52 HAF ones). The highest score wins, ties to the lower index. Rust
sums each dot product left to right in f64; so does :meth:`Policy.scores`
(one column of products at a time), because a BLAS dot product may add in
another order and move a near-tie.
"""

import json
import os
import sys

try:
    import numpy as np
except ImportError as _missing:
    raise SystemExit(
        f"error: {sys.executable} cannot import numpy ({_missing}): install "
        "python/requirements.txt into it, or set VANTAGE_PYTHON (docs/python.md)"
    ) from None

from .messages import STATE_LEN  # noqa: E402  (the paper's 52, generated from Rust)

FORMAT = "vantage.policy"
# Version 1 is the linear model; version 2 may add a forest of regression
# trees (``forest``), as Rust's POLICY_VERSION and LINEAR_VERSION.
LINEAR_VERSION = 1
VERSION = 2
CLASSES = 8


def _is_int(v) -> bool:
    # JSON true/false are bools, which Python counts as ints; 1.0 is no int.
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class PolicyFileError(Exception):
    """The policy file cannot be used; the text names the file and the field."""


# The fields Rust's Policy, HafConfig, Forest and Tree know (serde's
# deny_unknown_fields): a field Rust refuses is refused here too.
_KEYS = {"format", "version", "haf", "input_dims", "mean", "scale", "projection",
         "dims", "weights", "gain_weight", "forest", "report"}
_HAF_KEYS = {"cells", "unexplored_scale", "frame", "gains", "gain_margin_m"}
_FOREST_KEYS = {"min_leaf", "linear_share", "trees"}
_TREE_KEYS = {"feature", "threshold", "link", "costs"}


def _refuse_constant(name):
    raise ValueError(f"{name} is not a JSON number")


def _no_duplicates(pairs):
    doc = {}
    for key, value in pairs:
        if key in doc:
            raise ValueError(f"duplicate field `{key}`")
        doc[key] = value
    return doc


def _haf_problem(haf):
    """What HafConfig::validate (and serde) would refuse in `haf`, or None."""
    unknown = sorted(set(haf) - _HAF_KEYS)
    if unknown:
        return f"unknown field `{unknown[0]}`"
    cells = haf.get("cells", 5)
    if not _is_int(cells) or cells != 5:
        return f"`cells` = {cells!r}: use 5 to 5"
    scale = haf.get("unexplored_scale", 1.5)
    if not _is_number(scale) or not 0.1 <= scale <= 10.0:
        return f"`unexplored_scale` = {scale!r}: use 0.1 to 10"
    frame = haf.get("frame", "world")
    if frame not in ("world", "camera"):
        return f"`frame` = {frame!r}, expected `world` or `camera`"
    # A file without `gains` was written before they existed: no gains.
    gains = haf.get("gains", False)
    if not isinstance(gains, bool):
        return f"`gains` = {gains!r}, expected true or false"
    margin = haf.get("gain_margin_m", 0.04)
    if not _is_number(margin) or not (0.0 <= margin <= 1.0):
        return f"`gain_margin_m` = {margin!r}: use 0 to 1"
    return None


class Policy:
    """A loaded, checked policy."""

    def __init__(self, doc: dict, origin: str):
        def field(name, problem):
            return PolicyFileError(f"policy file {origin}: field `{name}`: {problem}")

        for name in ("format", "version", "haf", "input_dims", "mean", "scale", "projection", "dims", "weights", "report"):
            if name not in doc:
                raise field(name, "missing")
        unknown = sorted(set(doc) - _KEYS)
        if unknown:
            raise field(unknown[0], "unknown field (Rust refuses it too)")
        # `"forest": null` is no forest, as serde reads it.
        forest = doc.get("forest")
        if doc["format"] != FORMAT:
            raise field("format", f"{doc['format']!r}, expected `{FORMAT}`")
        if not _is_int(doc["version"]) or not LINEAR_VERSION <= doc["version"] <= VERSION:
            raise field("version", f"{doc['version']!r}, this reader reads versions {LINEAR_VERSION} to {VERSION}")
        if doc["version"] == LINEAR_VERSION and forest is not None:
            raise field("version", f"{LINEAR_VERSION} holds no forest; a forest needs {VERSION}")
        for name in ("input_dims", "dims"):
            if not _is_int(doc[name]) or doc[name] <= 0:
                raise field(name, f"{doc[name]!r}, expected a positive integer")
        d, k = doc["input_dims"], doc["dims"]
        # The encoder settings, as Rust checks them.
        haf = doc["haf"]
        if not isinstance(haf, dict):
            raise field("haf", f"{haf!r}, expected an object")
        problem = _haf_problem(haf)
        if problem:
            raise field("haf", problem)
        if not isinstance(doc["report"], dict):
            raise field("report", "expected an object")
        gains = haf.get("gains", False)
        want = STATE_LEN + CLASSES if gains else STATE_LEN
        if d != want:
            raise field("input_dims", f"{d}, but a state {'with' if gains else 'without'} the encoder's gains has {want} numbers")
        shapes = {
            "mean": d,
            "scale": d,
            "projection": d * k,
            "weights": CLASSES * (k + 1),
        }
        arrays = {}
        for name, want in shapes.items():
            values = doc[name]
            if not isinstance(values, list):
                raise field(name, f"expected a list of {want} numbers")
            bad = [i for i, v in enumerate(values) if not _is_number(v)]
            if bad:
                raise field(name, f"item {bad[0]} is {values[bad[0]]!r}, not a number")
            if len(values) != want:
                raise field(name, f"{len(values)} numbers, expected {want}")
            a = np.asarray(values, dtype=np.float64)
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise field(name, f"number {bad[0]} is not finite")
            arrays[name] = a
        bad = np.flatnonzero(arrays["scale"] <= 0)
        if bad.size:
            raise field("scale", f"number {bad[0]} is not positive")
        self.input_dims, self.dims = d, k
        self.mean, self.scale = arrays["mean"], arrays["scale"]
        self.projection = arrays["projection"].reshape(d, k)
        self.weights = arrays["weights"].reshape(CLASSES, k + 1)
        self.haf = haf
        # Beyond the paper: each direction's score adds gain_weight x its own
        # information gain, the state's numbers after the 52 HAF ones.
        self.gain_weight = doc.get("gain_weight", 0.0)
        if not _is_number(self.gain_weight) or not np.isfinite(self.gain_weight) or (self.gain_weight != 0 and not gains):
            raise field("gain_weight", f"{self.gain_weight!r}: a finite weight, and 0 unless the encoder's `gains` is set")
        self.gain_weight = float(self.gain_weight)
        # As Rust: the linear model's scores must stay finite over the
        # encoder's range, forest or not (a state of zeros, one of ones).
        for probe in (0.0, 1.0):
            with np.errstate(all="ignore"):
                scores = self._linear_scores(np.full(d, probe))
            bad = np.flatnonzero(~np.isfinite(scores))
            if bad.size:
                raise field("weights", f"the score of class {bad[0]} for a state of all {probe:g} is not finite: the numbers are too large")
        self.forest, self.linear_share = None, 0.0
        if forest is not None:
            trees, problem = _forest(forest, d)
            if problem:
                raise field("forest", problem)
            self.forest, self.linear_share = trees, float(forest["linear_share"]) + 0.0

    @classmethod
    def load(cls, path: str) -> "Policy":
        """Reads and checks a policy file."""
        # A device or a pipe (/dev/zero, a FIFO) would be read for ever.
        if os.path.exists(path) and not os.path.isfile(path):
            raise PolicyFileError(f"policy file {path}: not a regular file")
        try:
            with open(path, encoding="utf-8") as f:
                # JSON as serde reads it: no NaN or Infinity, no key twice.
                doc = json.load(f, parse_constant=_refuse_constant, object_pairs_hook=_no_duplicates)
        except OSError as e:
            raise PolicyFileError(f"policy file {path}: {e.strerror}") from e
        except json.JSONDecodeError as e:
            raise PolicyFileError(f"policy file {path}:{e.lineno}:{e.colno}: {e.msg}") from e
        except ValueError as e:  # bad UTF-8, NaN, a key twice
            raise PolicyFileError(f"policy file {path}: {e}") from e
        except RecursionError as e:
            raise PolicyFileError(f"policy file {path}: nested too deeply to be a policy") from e
        if not isinstance(doc, dict):
            raise PolicyFileError(f"policy file {path}: not a JSON object")
        try:
            return cls(doc, path)
        except OverflowError as e:
            raise PolicyFileError(f"policy file {path}: a number is too large for a float ({e})") from e

    def scores(self, state) -> np.ndarray:
        """The 8 class scores of a state (a sequence of float32 values): the
        linear model's, or with a forest its trees' blended with them."""
        x = np.zeros(self.input_dims, dtype=np.float64)
        values = np.asarray(state, dtype=np.float32)[: self.input_dims]
        x[: values.size] = values
        if self.forest is None:
            return self._linear_scores(x)
        trees = _forest_scores(self.forest, x.tolist())
        share = self.linear_share
        if share == 0.0:
            return trees
        linear = self._linear_scores(x).tolist()
        # As Rust's Forest::blend: share x linear + (1 - share) x trees.
        return np.array([share * linear[c] + (1.0 - share) * trees[c] for c in range(CLASSES)])

    def _linear_scores(self, x) -> np.ndarray:
        xs = (x - self.mean) / self.scale
        # f[k] = sum_j xs[j] * P[j, k], added in j order as Rust does.
        f = np.zeros(self.dims)
        for j in range(self.input_dims):
            f += xs[j] * self.projection[j]
        acc = np.zeros(CLASSES)
        for k in range(self.dims):
            acc += f[k] * self.weights[:, k]
        out = self.weights[:, self.dims] + acc
        if self.gain_weight != 0.0:
            out = out + self.gain_weight * x[STATE_LEN : STATE_LEN + CLASSES]
        return out

    def predict(self, state) -> int:
        """The direction index with the highest score (ties to the lower).

        As Rust's loop: a later score wins only when greater, so a NaN
        score never wins (np.argmax would pick the first NaN)."""
        s = self.scores(state)
        best = 0
        for c in range(1, CLASSES):
            if s[c] > s[best]:
                best = c
        return best


def _forest(doc, dims):
    """The forest's trees as lists of Python numbers (thresholds and costs
    rounded to float32, as Rust reads them), or the problem Rust names."""
    if isinstance(doc, dict) and set(doc) - _FOREST_KEYS:
        return None, f"unknown field `{sorted(set(doc) - _FOREST_KEYS)[0]}`"
    if not isinstance(doc, dict) or not isinstance(doc.get("trees"), list) or not _is_int(doc.get("min_leaf")) or not 0 <= doc["min_leaf"] < 2**64:
        return None, "expected an object with `min_leaf` (an integer), `linear_share` and `trees` (a list)"
    share = doc.get("linear_share")
    if not _is_number(share) or not 0.0 <= share <= 1.0:
        return None, f"linear_share {share!r}: use 0 to 1"
    if not doc["trees"]:
        return None, "no trees"
    trees = []
    for t, tree in enumerate(doc["trees"]):
        parsed, problem = _tree(tree, dims)
        if problem:
            return None, f"tree {t}: {problem}"
        trees.append(parsed)
    return trees, None


def _tree(doc, dims):
    names = ("feature", "threshold", "link", "costs")
    if isinstance(doc, dict) and set(doc) - _TREE_KEYS:
        return None, f"unknown field `{sorted(set(doc) - _TREE_KEYS)[0]}`"
    if not isinstance(doc, dict) or any(not isinstance(doc.get(n), list) for n in names):
        return None, "expected an object with the lists " + ", ".join(f"`{n}`" for n in names)
    feature, link = doc["feature"], doc["link"]
    if any(not _is_int(v) for v in feature) or any(not _is_int(v) or v < 0 for v in link):
        return None, "`feature` and `link` hold integers, `link` none below 0"
    if any(not _is_number(v) for v in doc["threshold"] + doc["costs"]):
        return None, "`threshold` and `costs` hold numbers"
    # Rust reads them as f32: beyond its range they are refused (as infinite here).
    with np.errstate(over="ignore"):
        threshold = np.asarray(doc["threshold"], dtype=np.float64).astype(np.float32).tolist()
        costs = np.asarray(doc["costs"], dtype=np.float64).astype(np.float32).tolist()
    bad = np.flatnonzero(~np.isfinite(np.asarray(threshold)))
    if bad.size:
        return None, f"node {bad[0]}: threshold is not finite"
    nodes = len(feature)
    if nodes == 0 or len(threshold) != nodes or len(link) != nodes:
        return None, (f"{nodes} features, {len(threshold)} thresholds and {len(link)} links: "
                      "one of each per node, at least one node")
    if len(costs) % CLASSES:
        return None, f"{len(costs)} costs: {CLASSES} per leaf"
    leaves = len(costs) // CLASSES
    for node in range(nodes):
        f, nxt = feature[node], link[node]
        bad = None
        if f == -1:
            if nxt >= leaves:
                bad = f"leaf row {nxt}, there are {leaves}"
        elif f < 0 or f >= dims:
            bad = f"feature {f}: -1 or a state number 0 to {dims - 1}"
        elif not np.isfinite(threshold[node]):
            bad = "threshold is not finite"
        elif nxt <= node + 1 or nxt >= nodes:
            bad = f"right child {nxt}: after node {node + 1} and below {nodes}"
        if bad:
            return None, f"node {node}: {bad}"
    bad = np.flatnonzero(~np.isfinite(np.asarray(costs)))
    if bad.size:
        return None, f"cost {bad[0]} is not finite"
    return (feature, threshold, link, costs), None


def _forest_scores(trees, x):
    """Minus the trees' mean cost per direction, summed tree by tree in
    float64 as Rust does; a state number below a split's threshold goes
    to the next node, the others to the split's right child."""
    total = [0.0] * CLASSES
    for feature, threshold, link, costs in trees:
        node = 0
        while feature[node] != -1:
            node = node + 1 if x[feature[node]] < threshold[node] else link[node]
        row = link[node] * CLASSES
        for c in range(CLASSES):
            total[c] += costs[row + c]
    n = float(len(trees))
    return np.array([-t / n for t in total])
