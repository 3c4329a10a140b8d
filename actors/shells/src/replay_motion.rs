//! The replay's motion: it answers the supervisor's requests from a
//! recording instead of a physics world. A view the run saw is sent again
//! exactly as motion sent it (camera and object poses, the move asked and
//! made); a grasp the run executed gets the report its execution got. A
//! request the recording has no answer for (a direction or a grasp the run
//! did not take, after a changed parameter) gets a `NotRecorded` notice: the
//! replay has left the recording there, and the episode ends saying so.

use crate::config_params::param;
use crate::shell::{Actor, Ports};
use crate::{topics, ActorKind, ShellError};
use std::path::PathBuf;
use vantage_recording::{EpisodeLog, ReplayLog};
use vantage_runtime::descriptor::{ParamKind, ParamSpec, ParamValue, Params};
use vantage_runtime::port::{Publisher, Subscriber};
use vantage_schemas::{
    CameraState, CycleRequest, ExecutionReport, Notice, NoticeReason, RequestKind, Stage,
};

/// The replay's motion actor.
pub struct ReplayMotion {
    log: ReplayLog,
    camera: Publisher<CameraState>,
    executed: Publisher<ExecutionReport>,
    notices: Publisher<Notice>,
}

/// What the recording answers a request with.
enum Answer {
    View(CameraState),
    Execution(ExecutionReport),
    Missing,
}

impl Actor for ReplayMotion {
    const KIND: ActorKind = ActorKind::ReplayMotion;
    type Inbox = Subscriber<CycleRequest>;

    fn describe() -> (&'static str, Vec<ParamSpec>) {
        let path = param(
            "path",
            ParamKind::Path,
            ParamValue::Str(String::new()),
            None,
            "the recording (MCAP) whose views and executions answer the requests, or a run folder: all its recordings as one",
        );
        (
            "motion for `vantage replay`: answers requests from a recording, without physics",
            vec![path],
        )
    }

    fn open(ports: &Ports<'_>, params: &Params) -> Result<(Self::Inbox, Self), ShellError> {
        let path = PathBuf::from(params.string("path")?);
        if path.as_os_str().is_empty() {
            return Err(ShellError::NoRecordingPath);
        }
        let small = topics::small_topic();
        let motion = ReplayMotion {
            log: ReplayLog::read_any(&path)?,
            camera: ports.publisher(topics::CAMERA, small)?,
            executed: ports.publisher(topics::EXECUTED, small)?,
            notices: ports.publisher(topics::NOTICE, small)?,
        };
        Ok((ports.subscriber(topics::REQUEST, small)?, motion))
    }

    fn handle(&mut self, req: CycleRequest) -> Result<(), ShellError> {
        let mut tag = req.tag;
        tag.stamp(Stage::Motion);
        let episode = self.log.episodes.get(&req.tag.episode);
        match episode.map_or(Ok(Answer::Missing), |ep| answer(ep, &req))? {
            Answer::View(mut state) => {
                state.tag = tag;
                Ok(self.camera.send(state)?)
            }
            Answer::Execution(mut report) => {
                report.tag = tag;
                Ok(self.executed.send(report)?)
            }
            Answer::Missing => {
                let notice = Notice {
                    tag,
                    reason: NoticeReason::NotRecorded as u32,
                    _pad: 0,
                };
                Ok(self.notices.send(notice)?)
            }
        }
    }
}

/// The recorded answer to `req`, if the run made this very request.
fn answer(ep: &EpisodeLog, req: &CycleRequest) -> Result<Answer, ShellError> {
    let t = req.tag;
    if let RequestKind::Execute = req.kind()? {
        let key = (t.cycle, req.execution);
        let same = ep.executes.get(&key).is_some_and(|x| x.asks_for(req));
        return Ok(match ep.executions.get(&key).filter(|_| same) {
            Some(x) => Answer::Execution(x.report(t)),
            None => Answer::Missing,
        });
    }
    let Some(view) = ep.views.get(&t.cycle) else {
        return Ok(Answer::Missing);
    };
    let kind = req.kind()?;
    let same = view.at.seed == t.seed
        && view.object_id == req.object_id
        && view.fresh == (kind == RequestKind::Look)
        && match kind {
            RequestKind::Start => view.start_rad == [req.initial_theta_rad, req.initial_phi_rad],
            RequestKind::Step => view.asked == req.direction,
            _ => true,
        };
    Ok(match same {
        true => Answer::View(view.state(t)),
        false => Answer::Missing,
    })
}
