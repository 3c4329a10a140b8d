"""The learned policy in numpy: the same file and the same arithmetic as
``actors/episode/src/policy.rs``, so it chooses the same direction for the
same HAF state, bit for bit.

The file (``policies/default.json``) standardises the 52 state values,
projects them (PCA then LDA as one matrix) and scores each of the 8
directions linearly; the highest score wins, ties to the lower index. Rust
sums each dot product left to right in f64; so does :meth:`Policy.scores`
(one column of products at a time), because a BLAS dot product may add in
another order and move a near-tie.
"""

import json

import numpy as np

FORMAT = "vantage.policy"
VERSION = 1
CLASSES = 8


class PolicyFileError(Exception):
    """The policy file cannot be used; the text names the file and the field."""


class Policy:
    """A loaded, checked policy."""

    def __init__(self, doc: dict, origin: str):
        def field(name, problem):
            return PolicyFileError(f"policy file {origin}: field `{name}`: {problem}")

        for name in ("format", "version", "input_dims", "mean", "scale", "projection", "dims", "weights"):
            if name not in doc:
                raise field(name, "missing")
        if doc["format"] != FORMAT:
            raise field("format", f"`{doc['format']}`, expected `{FORMAT}`")
        if doc["version"] != VERSION:
            raise field("version", f"{doc['version']}, this reader reads version {VERSION}")
        d, k = doc["input_dims"], doc["dims"]
        if not (isinstance(d, int) and isinstance(k, int) and d > 0 and k > 0):
            raise field("dims", f"input_dims {d!r} and dims {k!r} must be positive integers")
        shapes = {
            "mean": d,
            "scale": d,
            "projection": d * k,
            "weights": CLASSES * (k + 1),
        }
        arrays = {}
        for name, want in shapes.items():
            try:
                a = np.asarray(doc[name], dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise field(name, f"not a list of numbers ({e})") from e
            if a.ndim != 1 or a.size != want:
                raise field(name, f"{a.size} numbers, expected {want}")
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
        self.haf = doc.get("haf")

    @classmethod
    def load(cls, path: str) -> "Policy":
        """Reads and checks a policy file."""
        try:
            with open(path, encoding="utf-8") as f:
                doc = json.load(f)
        except OSError as e:
            raise PolicyFileError(f"policy file {path}: {e.strerror}") from e
        except json.JSONDecodeError as e:
            raise PolicyFileError(f"policy file {path}:{e.lineno}:{e.colno}: {e.msg}") from e
        if not isinstance(doc, dict):
            raise PolicyFileError(f"policy file {path}: not a JSON object")
        return cls(doc, path)

    def scores(self, state) -> np.ndarray:
        """The 8 class scores of a state (a sequence of float32 values)."""
        x = np.zeros(self.input_dims, dtype=np.float64)
        values = np.asarray(state, dtype=np.float32)[: self.input_dims]
        x[: values.size] = values
        xs = (x - self.mean) / self.scale
        # f[k] = sum_j xs[j] * P[j, k], added in j order as Rust does.
        f = np.zeros(self.dims)
        for j in range(self.input_dims):
            f += xs[j] * self.projection[j]
        acc = np.zeros(CLASSES)
        for k in range(self.dims):
            acc += f[k] * self.weights[:, k]
        return self.weights[:, self.dims] + acc

    def predict(self, state) -> int:
        """The direction index with the highest score (ties to the lower)."""
        return int(np.argmax(self.scores(state)))
