//! The encoder actor: the 52-number HAF state of each fused cloud, for the
//! policy.

use crate::config_params;
use crate::shell::{Actor, Ports};
use crate::wire::fused_output;
use crate::{topics, ActorKind, ShellError};
use vantage_perception::{encode, HafConfig};
use vantage_runtime::descriptor::{ParamSpec, Params};
use vantage_runtime::port::{Publisher, SliceSubscriber};
use vantage_schemas::{Cloud, FusedHeader, Point, Stage, StateMsg};

/// The encoder actor.
pub struct Encoder {
    config: HafConfig,
    states: Publisher<StateMsg>,
}

impl Actor for Encoder {
    const KIND: ActorKind = ActorKind::Encoder;
    type Inbox = SliceSubscriber<FusedHeader, Point>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        (
            "the 52-number HAF state of the fused cloud",
            config_params::specs::<HafConfig>("HAF encoder (docs/method.md section 7)"),
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let config: HafConfig = config_params::config(params)?;
        config.validate()?;
        let fused = ports.cloud_subscriber(topics::FUSED, topics::cloud_topic())?;
        let encoder = Encoder {
            config,
            states: ports.publisher(topics::STATE, topics::small_topic())?,
        };
        Ok((fused, encoder))
    }

    fn handle(&mut self, cloud: Cloud<'_, FusedHeader>) -> Result<(), ShellError> {
        let c = &cloud.header().camera;
        // The view relative to the episode's start: the state the policy learned on.
        let values = encode(&fused_output(&cloud), c.view_rad, c.start_rad, &self.config);
        let mut msg = StateMsg {
            tag: cloud.header().tag,
            ..Default::default()
        };
        msg.tag.stamp(Stage::Encoder);
        for (slot, v) in msg.values.iter_mut().zip(values) {
            *slot = v;
        }
        Ok(self.states.send(msg)?)
    }
}
