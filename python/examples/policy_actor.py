"""The policy actor in Python: reads each HAF state from `state`, chooses
the next direction with the shipped policy in numpy, and publishes it on
`direction`, exactly as the Rust policy actor does (launch/python_policy.toml).

    policy_actor.py [--policy FILE]

FILE defaults to the actor's `policy_file` param, else to
policies/default.json beside this repository's python/.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import vantage  # noqa: E402
from vantage import messages as m  # noqa: E402
from vantage.policy import Policy, PolicyFileError  # noqa: E402

SHIPPED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "policies", "default.json")


def validate(sample) -> None:
    """A state is usable when its length is one a state has and every value
    is finite (as Rust's Validate)."""
    state = sample.payload().contents
    if state.len not in (m.STATE_LEN, m.STATE_CAPACITY):
        raise vantage.Rejected(
            f"len is {state.len}, expected {m.STATE_LEN} (HAF) or {m.STATE_CAPACITY} (HAF and gains)"
        )
    vantage.finite("values", state.values)


def serve(flag_file) -> None:
    actor = vantage.Actor()
    method = actor.params.get("method", "policy")
    if method != "policy":
        raise vantage.ActorError(
            f"param `method` is {method!r}: this actor plays the learned policy only (\"policy\")"
        )
    # --policy, else the descriptor's `policy_file` param, else the shipped file.
    policy_file = flag_file or actor.params.get("policy_file") or SHIPPED
    if not isinstance(policy_file, str):
        raise vantage.ActorError(f"param `policy_file` must be a path, found {policy_file!r}")
    if not os.path.isabs(policy_file) and not os.path.exists(policy_file):
        # An external actor's params are not resolved against its
        # descriptor, as the Rust policy actor's are: say how to.
        raise vantage.ActorError(
            f"policy file {policy_file}: not found from the working directory {os.getcwd()}; "
            f"for a path beside the descriptor write \"{{dir}}/{policy_file}\" in `policy_file`"
        )
    try:
        policy = Policy.load(policy_file)
    except PolicyFileError as e:
        raise vantage.ActorError(str(e)) from e
    directions = actor.publish("direction", m.DirectionReport)

    def on_state(sample) -> None:
        state = sample.payload().contents
        if state.len != policy.input_dims:
            # As the Rust actor: a message of the wrong length is dropped, named.
            print(
                f"[policy] a state of {state.len} numbers; the policy reads {policy.input_dims} "
                "(the encoder's `gains` must be as the policy was trained)",
                file=sys.stderr,
                flush=True,
            )
            return
        report = m.DirectionReport()
        report.tag = state.tag
        report.direction = policy.predict(state.values[: state.len])
        vantage.stamp(report.tag, m.STAGE_POLICY)
        directions.send(report)

    actor.subscribe("state", m.StateMsg, on_state, validate=validate)
    actor.run_loop()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", help="the policy file (JSON); default: the `policy_file` param, else the shipped policy")
    args = parser.parse_args()
    vantage.main(lambda: serve(args.policy))
