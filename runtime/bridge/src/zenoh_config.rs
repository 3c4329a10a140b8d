//! The Zenoh session's configuration: explicit endpoints, no scouting,
//! queues for large samples.

use std::fmt;

/// Where this host's Zenoh session listens and whom it connects to, as
/// Zenoh locators (`tcp/127.0.0.1:7447`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Endpoints {
    /// Locators this host listens on.
    pub listen: Vec<String>,
    /// Locators of other hosts this host connects to (retried until they answer).
    pub connect: Vec<String>,
    /// Multicast scouting: find peers on the local network by themselves
    /// (off unless asked for: it connects to every peer it finds).
    pub scouting: bool,
}

/// An endpoint Zenoh cannot use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EndpointError {
    /// The locator as given.
    pub endpoint: String,
    /// What is wrong with it.
    pub reason: String,
}

impl fmt::Display for EndpointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "endpoint `{}`: {}", self.endpoint, self.reason)
    }
}

impl std::error::Error for EndpointError {}

/// The protocols the bridge accepts (its carrier's Zenoh is built with
/// them); only `tcp` is exercised by vantage's tests.
const PROTOCOLS: [&str; 3] = ["tcp", "udp", "quic"];

impl Endpoints {
    /// Checks each locator's form (`PROTOCOL/ADDRESS:PORT`); Zenoh itself
    /// then resolves the address when the session opens.
    pub fn check(&self) -> Result<(), EndpointError> {
        for endpoint in self.listen.iter().chain(&self.connect) {
            let err = |reason: String| EndpointError {
                endpoint: endpoint.clone(),
                reason,
            };
            let Some((protocol, address)) = endpoint.split_once('/') else {
                return Err(err(
                    "write it as PROTOCOL/ADDRESS:PORT, e.g. tcp/127.0.0.1:7447".into(),
                ));
            };
            if !PROTOCOLS.contains(&protocol) {
                return Err(err(format!(
                    "protocol `{protocol}` is not one of {}",
                    PROTOCOLS.join(", ")
                )));
            }
            let port = address
                .rsplit_once(':')
                .map(|(_, p)| p.split('#').next().unwrap_or(""));
            if !port.is_some_and(|p| p.parse::<u16>().is_ok_and(|p| p > 0)) {
                return Err(err("needs a port from 1 to 65535 after the last `:`".into()));
            }
        }
        if self.listen.is_empty() && self.connect.is_empty() && !self.scouting {
            return Err(EndpointError {
                endpoint: String::new(),
                reason: "no endpoint to listen on or connect to, and scouting is off: this host could reach no other".into(),
            });
        }
        Ok(())
    }

    /// The session's configuration as JSON5 (JSON is JSON5).
    pub fn to_json5(&self) -> String {
        let config = serde_json::json!({
            "mode": "peer",
            "listen": { "endpoints": self.listen, "exit_on_failure": true },
            // A host started before its peer keeps trying to reach it.
            "connect": {
                "endpoints": self.connect,
                "timeout_ms": -1,
                "exit_on_failure": false,
                "retry": { "period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2 }
            },
            "scouting": {
                "multicast": { "enabled": self.scouting },
                "gossip": { "enabled": false }
            },
            "transport": {
                "link": {
                    "tx": {
                        "queue": {
                            // A 640 x 480 cloud is about 60 batches of 64 kB:
                            // the most batches Zenoh allows, and a wait long
                            // enough that a cloud is delayed, never dropped.
                            "size": { "data": 16 },
                            "congestion_control": {
                                "drop": { "wait_before_drop": 100000, "max_wait_before_drop_fragments": 2000000 }
                            }
                        }
                    },
                    "rx": { "buffer_size": 16777216 }
                }
            }
        });
        config.to_string()
    }

    /// The Zenoh configuration.
    pub fn zenoh(&self) -> Result<zenoh::Config, String> {
        zenoh::Config::from_json5(&self.to_json5()).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eps(listen: &[&str], connect: &[&str]) -> Endpoints {
        Endpoints {
            listen: listen.iter().map(|s| s.to_string()).collect(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
            scouting: false,
        }
    }

    #[test]
    fn endpoints_need_a_protocol_and_a_port() {
        assert!(eps(&["tcp/127.0.0.1:7447"], &[]).check().is_ok());
        let e = eps(&["127.0.0.1:7447"], &[]).check().unwrap_err();
        assert!(e.reason.contains("PROTOCOL/ADDRESS:PORT"), "{e}");
        let e = eps(&[], &["ws/127.0.0.1:7447"]).check().unwrap_err();
        assert!(e.reason.contains("protocol `ws`"), "{e}");
        let e = eps(&[], &["tcp/127.0.0.1:99999"]).check().unwrap_err();
        assert!(e.reason.contains("port"), "{e}");
        assert!(eps(&[], &[]).check().is_err(), "a host that reaches nobody");
    }

    #[test]
    fn the_configuration_is_one_zenoh_accepts_with_scouting_off() {
        let config = eps(&["tcp/127.0.0.1:7447"], &["tcp/127.0.0.1:7448"]);
        let json = config.to_json5();
        assert!(json.contains("\"multicast\":{\"enabled\":false}"), "{json}");
        config.zenoh().expect("zenoh parses its configuration");
    }
}
