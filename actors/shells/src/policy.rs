//! The policy actor: chooses the next direction from each HAF state, with
//! the learned policy or one of the baselines.

use crate::config_params::param;
use crate::shell::{Actor, Ports};
use crate::{topics, ActorKind, ShellError};
use std::path::Path;
use vantage_episode::baselines::{heuristic_direction, random_direction};
use vantage_episode::Policy as Model;
use vantage_runtime::descriptor::{ParamKind, ParamSpec, ParamValue, Params};
use vantage_runtime::port::{Publisher, Subscriber};
use vantage_schemas::{Direction, DirectionReport, Stage, StateMsg};

/// How the policy actor chooses (its `method` parameter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The learned policy.
    Policy,
    /// A uniformly random direction, drawn from the episode's seed.
    Random,
    /// The fixed sequence of the heuristic baseline.
    Heuristic,
}

impl Method {
    /// Every method, in the order the parameter's doc lists them.
    pub const ALL: [Method; 3] = [Method::Policy, Method::Random, Method::Heuristic];

    /// The method's name in descriptors.
    pub fn name(self) -> &'static str {
        match self {
            Method::Policy => "policy",
            Method::Random => "random",
            Method::Heuristic => "heuristic",
        }
    }

    /// The method a descriptor names.
    pub fn from_name(name: &str) -> Result<Method, ShellError> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| ShellError::Choice {
                name: "method",
                value: name.to_string(),
                allowed: "policy, random, heuristic",
            })
    }
}

/// The policy actor.
pub struct Policy {
    method: Method,
    /// The learned model, for [`Method::Policy`].
    model: Option<Model>,
    directions: Publisher<DirectionReport>,
}

impl Policy {
    /// The method and, for a learned policy, its model, from the parameters.
    fn configured(params: &Params) -> Result<(Method, Option<Model>), ShellError> {
        let method = Method::from_name(&params.string("method")?)?;
        let model = match method {
            Method::Policy => {
                // An empty file name means the policy built into the binary.
                let file = params.string("policy_file")?;
                Some(match file.as_str() {
                    "" => Model::shipped()?,
                    path => Model::load(Path::new(path))?,
                })
            }
            Method::Random | Method::Heuristic => None,
        };
        Ok((method, model))
    }

    /// Checks the parameters as [`Actor::open`] will.
    pub fn check(params: &Params) -> Result<(), ShellError> {
        Self::configured(params).map(|_| ())
    }
}

impl Actor for Policy {
    const KIND: ActorKind = ActorKind::Policy;
    type Inbox = Subscriber<StateMsg>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        let method = param(
            "method",
            ParamKind::Str,
            ParamValue::Str("policy".into()),
            None,
            "policy, random or heuristic",
        );
        let file = param(
            "policy_file",
            ParamKind::Path,
            ParamValue::Str(String::new()),
            None,
            "the policy file for method `policy`, relative to the descriptor (empty: the shipped policy, built in)",
        );
        (
            "chooses the next direction: the learned policy or a baseline",
            vec![method, file],
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let (method, model) = Self::configured(params)?;
        let states = ports.subscriber(topics::STATE, topics::small_topic())?;
        let policy = Policy {
            method,
            model,
            directions: ports.publisher(topics::DIRECTION, topics::small_topic())?,
        };
        Ok((states, policy))
    }

    fn handle(&mut self, state: StateMsg) -> Result<(), ShellError> {
        let step = state.tag.cycle as usize;
        let direction: Direction = match (&self.model, self.method) {
            (Some(model), _) => {
                let values = state.state();
                if values.len() != model.input_dims {
                    return Err(ShellError::StateLength {
                        got: values.len(),
                        expected: model.input_dims,
                    });
                }
                model.predict(values)
            }
            (None, Method::Random) => random_direction(state.tag.seed, step),
            (None, _) => heuristic_direction(step),
        };
        let mut tag = state.tag;
        tag.stamp(Stage::Policy);
        let report = DirectionReport {
            tag,
            direction: direction.index() as u32,
            _pad: 0,
        };
        Ok(self.directions.send(report)?)
    }
}
