//! The encoder actor: the 52-number HAF state of each fused cloud (60 with
//! each direction's information gain), for the policy.

use crate::config_params;
use crate::shell::{Actor, Ports};
use crate::wire::fused_output;
use crate::{topics, ActorKind, ShellError};
use vantage_episode::state::next_views_around;
use vantage_episode::EpisodeConfig;
use vantage_perception::{encode, HafConfig};
use vantage_runtime::descriptor::{ParamSpec, Params};
use vantage_runtime::port::{Publisher, SliceSubscriber};
use vantage_schemas::{Cloud, FusedHeader, Point, Stage, StateMsg};

/// The encoder actor.
pub struct Encoder {
    config: HafConfig,
    /// The viewsphere and camera the gains' next views are placed with:
    /// the defaults, as the motion actor's sphere (a sensor given another
    /// field of view is counted with the default one).
    episode: EpisodeConfig,
    states: Publisher<StateMsg>,
}

impl Actor for Encoder {
    const KIND: ActorKind = ActorKind::Encoder;
    type Inbox = SliceSubscriber<FusedHeader, Point>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        (
            "the 52-number HAF state of the fused cloud (60 with `gains`)",
            config_params::specs::<HafConfig>("HAF encoder (docs/method.md section 7)"),
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let config: HafConfig = config_params::config(params)?;
        config.validate()?;
        let fused = ports.cloud_subscriber(topics::FUSED, topics::cloud_topic())?;
        let encoder = Encoder {
            config,
            episode: EpisodeConfig::new(),
            states: ports.publisher(topics::STATE, topics::small_topic())?,
        };
        Ok((fused, encoder))
    }

    fn handle(&mut self, cloud: Cloud<'_, FusedHeader>) -> Result<(), ShellError> {
        let c = &cloud.header().camera;
        // The view relative to the episode's start: the state the policy learned on.
        let fused = fused_output(&cloud);
        let next = next_views_around(fused.first_centroid, c.view_rad, &self.episode);
        let values = encode(&fused, c.view_rad, c.start_rad, &self.config, &next);
        let mut msg = StateMsg {
            tag: cloud.header().tag,
            len: values.len() as u32,
            ..Default::default()
        };
        msg.tag.stamp(Stage::Encoder);
        // encode gives 52 or 60 numbers, as StateMsg holds.
        msg.values[..values.len()].copy_from_slice(&values);
        Ok(self.states.send(msg)?)
    }
}
