"""Unit tests of the Python package (run by tests/python.rs, or
`python -m unittest discover -s python/tests` with the requirements)."""

import ctypes
import json
import math
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import vantage  # noqa: E402
from vantage import messages as m  # noqa: E402
from vantage.policy import CLASSES, Policy, PolicyFileError  # noqa: E402

SHIPPED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "policies", "default.json")


class Layouts(unittest.TestCase):
    def test_every_mirror_is_laid_out_as_rust_measured(self):
        vantage.check_layouts()
        self.assertEqual(ctypes.sizeof(m.StateMsg), m.StateMsg._layout_[0])

    def test_a_mirror_that_differs_is_named_with_its_field(self):
        class StateMsg(ctypes.Structure):
            _fields_ = [("tag", m.Tag), ("values", ctypes.c_float * 51)]
            _layout_ = m.StateMsg._layout_

            @staticmethod
            def type_name():
                return "vantage.StateMsg.v2"

        with self.assertRaises(vantage.ActorError) as e:
            vantage.check_layouts([StateMsg])
        self.assertIn("vantage.StateMsg.v2", str(e.exception))
        self.assertIn("values", str(e.exception))


class Validation(unittest.TestCase):
    def test_a_value_that_is_not_finite_is_named_by_index(self):
        vantage.finite("values", [0.0, 1.5])
        with self.assertRaises(vantage.Rejected) as e:
            vantage.finite("values", [0.0, math.nan])
        self.assertIn("values[1]", str(e.exception))

    def test_an_actor_outside_a_dataflow_says_what_is_missing(self):
        saved = os.environ.pop("VANTAGE_RUN", None)
        try:
            with self.assertRaises(vantage.ActorError) as e:
                vantage.Actor()
            self.assertIn("VANTAGE_RUN", str(e.exception))
        finally:
            if saved is not None:
                os.environ["VANTAGE_RUN"] = saved

    def test_malformed_params_are_named_with_their_position(self):
        os.environ["VANTAGE_PARAMS"] = '{"method": }'
        try:
            with self.assertRaises(vantage.ActorError) as e:
                vantage.Actor(run="t")
            self.assertIn("line 1 column 12", str(e.exception))
        finally:
            del os.environ["VANTAGE_PARAMS"]


def sequential_scores(doc, state):
    """Rust's arithmetic written out in plain Python floats, as a reference."""
    d, k = doc["input_dims"], doc["dims"]
    xs = [(float(state[j]) - doc["mean"][j]) / doc["scale"][j] for j in range(d)]
    f = []
    for c in range(k):
        acc = 0.0
        for j in range(d):
            acc += xs[j] * doc["projection"][j * k + c]
        f.append(acc)
    out = []
    for c in range(CLASSES):
        row = doc["weights"][c * (k + 1) : (c + 1) * (k + 1)]
        acc = 0.0
        for a, b in zip(f, row):
            acc += a * b
        score = row[k] + acc
        if doc.get("gain_weight", 0.0) != 0.0:
            score += doc["gain_weight"] * float(state[52 + c])
        out.append(score)
    return out


def linear(doc):
    """The shipped file's linear model alone (a forest file carries one)."""
    doc = {k: v for k, v in doc.items() if k != "forest"}
    doc["version"] = 1
    return doc


def hand_forest(doc):
    """Two copies of Rust's test tree (actors/episode/src/forest.rs): x0 < 0.5
    ? (x1 < 0.5 ? leaf 0 : leaf 1) : leaf 2, leaf k costing k + c; the
    second copy costs 2 more."""
    tree = {
        "feature": [0, 1, -1, -1, -1],
        "threshold": [0.5, 0.5, 0.0, 0.0, 0.0],
        "link": [4, 3, 0, 1, 2],
        "costs": [float(k + c) for k in range(3) for c in range(CLASSES)],
    }
    shifted = json.loads(json.dumps(dict(tree, costs=[v + 2.0 for v in tree["costs"]])))
    return dict(doc, version=2, forest={"min_leaf": 1, "linear_share": 0.0, "trees": [tree, shifted]})


class PolicyFile(unittest.TestCase):
    def setUp(self):
        with open(SHIPPED, encoding="utf-8") as f:
            self.doc = json.load(f)

    def write(self, doc):
        f = tempfile.NamedTemporaryFile("w", suffix=".json", delete=False)
        json.dump(doc, f)
        f.close()
        self.addCleanup(os.unlink, f.name)
        return f.name

    def test_scores_are_rust_s_sums_to_the_bit(self):
        policy = Policy.load(self.write(linear(self.doc)))
        d = self.doc["input_dims"]
        values = (ctypes.c_float * d)()
        for trial in range(200):
            for j in range(d):
                values[j] = ((trial * 53 + j * 17) % 101) / 100.0
            got = list(policy.scores(values))
            self.assertEqual(got, sequential_scores(linear(self.doc), list(values)))
            self.assertEqual(policy.predict(values), got.index(max(got)))

    def test_bad_files_are_refused_naming_the_field(self):
        d = self.doc["input_dims"]
        no_gains = dict(self.doc["haf"], gains=False)
        for field, value, says in [
            ("format", "other", "`format`"),
            ("version", 3, "`version`: 3, this reader reads versions 1 to 2"),
            ("mean", [0.0] * 3, f"`mean`: 3 numbers, expected {d}"),
            ("scale", [0.0] * d, "`scale`: number 0 is not positive"),
            ("weights", "x", "`weights`: expected a list of 64 numbers"),
            ("weights", [[0.0] * 64], "`weights`: item 0 is [0.0"),
            ("mean", ["0.5"] * d, "`mean`: item 0 is '0.5', not a number"),
            ("mean", [True] * d, "`mean`: item 0 is True"),
            ("input_dims", True, "`input_dims`: True, expected a positive integer"),
            ("version", 1.0, "`version`: 1.0"),
            ("haf", no_gains, "`input_dims`: 60, but a state without the encoder's gains has 52"),
            ("haf", dict(self.doc["haf"], gains="true"), "`haf`: `gains` = 'true', expected true or false"),
            ("haf", dict(self.doc["haf"], gain_margin_m=-1.0), "`haf`: `gain_margin_m` = -1.0: use 0 to 1"),
            ("haf", dict(self.doc["haf"], gain_margin_m="x"), "`haf`: `gain_margin_m` = 'x'"),
            ("input_dims", 52, "`input_dims`: 52, but a state with the encoder's gains has 60"),
            ("gain_weight", "0.4", "`gain_weight`: '0.4'"),
            ("depth", 3, "`depth`: unknown field"),
            ("haf", dict(self.doc["haf"], cells=0), "`haf`: `cells` = 0: use 5 to 5"),
            ("haf", dict(self.doc["haf"], frame="sideways"), "`haf`: `frame` = 'sideways'"),
            ("haf", dict(self.doc["haf"], depth=1), "`haf`: unknown field `depth`"),
            ("weights", [1e308] * len(self.doc["weights"]), "`weights`: the score of class 0 for a state of all 0 is not finite"),
            ("report", None, "`report`: expected an object"),
        ]:
            doc = dict(self.doc, **{field: value})
            with self.assertRaises(PolicyFileError) as e:
                Policy.load(self.write(doc))
            self.assertIn(says, str(e.exception), field)
        doc = dict(self.doc)
        del doc["projection"]
        with self.assertRaises(PolicyFileError) as e:
            Policy.load(self.write(doc))
        self.assertIn("`projection`: missing", str(e.exception))
        with self.assertRaises(PolicyFileError) as e:
            Policy.load("/no/such/policy.json")
        self.assertIn("/no/such/policy.json", str(e.exception))

    def test_a_forest_walks_as_rust_s_and_averages_its_trees(self):
        policy = Policy.load(self.write(hand_forest(self.doc)))
        state = [0.0] * self.doc["input_dims"]
        state[0], state[1] = 0.2, 0.7
        # Leaf 1 of both trees: minus the mean of 1 + c and 3 + c.
        self.assertEqual(list(policy.scores(state)), [-(2.0 + c) for c in range(CLASSES)])
        # At the threshold a state goes right, as in Rust.
        state[0] = 0.5
        self.assertEqual(policy.scores(state)[0], -3.0)
        self.assertEqual(policy.predict(state), 0)
        # Blended: a quarter of the linear scores, three quarters the trees'.
        doc = hand_forest(self.doc)
        doc["forest"]["linear_share"] = 0.25
        blended = Policy.load(self.write(doc))
        as_f32 = list((ctypes.c_float * len(state))(*state))
        linear_scores = sequential_scores(linear(doc), as_f32)
        want = [0.25 * linear_scores[c] + 0.75 * policy.scores(state)[c] for c in range(CLASSES)]
        self.assertEqual(list(blended.scores(state)), want)

    def test_a_damaged_forest_is_refused_naming_tree_and_node_as_rust_does(self):
        def damaged(change):
            doc = hand_forest(self.doc)
            tree = doc["forest"]["trees"][1]
            change(doc, tree)
            return doc

        for change, says in [
            (lambda d, t: t["link"].__setitem__(1, 1), "`forest`: tree 1: node 1: right child 1"),
            (lambda d, t: t["feature"].__setitem__(0, 60), "tree 1: node 0: feature 60: -1 or a state number 0 to 59"),
            (lambda d, t: t["link"].__setitem__(4, 3), "node 4: leaf row 3, there are 3"),
            (lambda d, t: t["costs"].pop(), "tree 1: 23 costs: 8 per leaf"),
            (lambda d, t: t["threshold"].pop(), "5 features, 4 thresholds and 5 links"),
            (lambda d, t: t["link"].__setitem__(0, -4), "none below 0"),
            (lambda d, t: t["costs"].__setitem__(9, "x"), "hold numbers"),
            (lambda d, t: t["costs"].__setitem__(9, 1e39), "cost 9 is not finite"),
            (lambda d, t: d["forest"].__setitem__("trees", []), "`forest`: no trees"),
            (lambda d, t: d["forest"].__setitem__("linear_share", 1.5), "`forest`: linear_share 1.5: use 0 to 1"),
            (lambda d, t: d.__setitem__("version", 1), "`version`: 1 holds no forest"),
            (lambda d, t: t.__setitem__("depth", 3), "tree 1: unknown field `depth`"),
            (lambda d, t: d["forest"].__setitem__("depth", 3), "`forest`: unknown field `depth`"),
            (lambda d, t: t["threshold"].__setitem__(2, 1e39), "tree 1: node 2: threshold is not finite"),
            (lambda d, t: d["forest"].__setitem__("min_leaf", 2**64), "`forest`: expected an object with `min_leaf`"),
        ]:
            with self.assertRaises(PolicyFileError) as e:
                Policy.load(self.write(damaged(change)))
            self.assertIn(says, str(e.exception))

    def test_json_serde_refuses_is_refused_and_a_null_forest_is_none(self):
        text = json.dumps(self.doc)
        for bad, says in [
            (text.replace('"dims":', '"dims": 7, "dims":', 1), "duplicate field `dims`"),
            (text.replace('"gain_weight": ', '"gain_weight": NaN, "x": ', 1), "NaN is not a JSON number"),
            ("[" * 100000 + "]" * 100000, "nested too deeply"),
            (json.dumps(dict(self.doc, mean=[int("9" * 400)] + self.doc["mean"][1:])), "too large for a float"),
        ]:
            path = self.write({})
            with open(path, "w", encoding="utf-8") as f:
                f.write(bad)
            with self.assertRaises(PolicyFileError) as e:
                Policy.load(path)
            self.assertIn(says, str(e.exception))
        path = self.write({})
        with open(path, "wb") as f:
            f.write(b'{"format": "\xff"}')
        with self.assertRaises(PolicyFileError):
            Policy.load(path)
        # serde reads `"forest": null` as no forest, in a file of either version.
        for version in (1, 2):
            policy = Policy.load(self.write(dict(linear(self.doc), version=version, forest=None)))
            self.assertIsNone(policy.forest)

    def test_a_nan_score_never_wins_as_in_rust(self):
        policy = Policy.load(SHIPPED)
        policy.scores = lambda state: [1.0, math.nan, 2.0, math.nan, 0.0, 0.0, 0.0, 0.0]
        self.assertEqual(policy.predict([0.0] * 60), 2)
        policy.scores = lambda state: [math.nan, 5.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        # Rust starts from index 0 and a NaN compares false both ways.
        self.assertEqual(policy.predict([0.0] * 60), 0)

    def test_a_path_that_is_not_a_regular_file_is_refused_at_once(self):
        fifo = os.path.join(tempfile.mkdtemp(), "fifo")
        os.mkfifo(fifo)
        self.addCleanup(os.unlink, fifo)
        for path in ("/dev/zero", fifo, tempfile.gettempdir()):
            with self.assertRaises(PolicyFileError) as e:
                Policy.load(path)
            self.assertIn("not a regular file", str(e.exception))

    def test_a_file_that_is_not_json_is_refused_with_its_line(self):
        path = self.write({})
        with open(path, "w", encoding="utf-8") as f:
            f.write('{\n  "format": nope\n}')
        with self.assertRaises(PolicyFileError) as e:
            Policy.load(path)
        self.assertIn(":2:", str(e.exception))


if __name__ == "__main__":
    unittest.main()
