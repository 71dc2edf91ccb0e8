//! The DDS participant: domain from `ROS_DOMAIN_ID`, and a loopback-only
//! mode (RustDDS `with_only_networks([127.0.0.1])`) selected by
//! `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` or `--localhost-only`.
//!
//! ros2-client reads no `ROS_*` variable itself and `Context::new()` always
//! uses domain 0, so the participant is built here and wrapped with
//! `Context::from_domain_participant`.

use std::net::{IpAddr, Ipv4Addr};

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::Context;
use thiserror::Error;

/// Why the DDS context could not be made.
#[derive(Debug, Error)]
pub enum ContextError {
    /// `ROS_DOMAIN_ID` is not a number in range.
    #[error("ROS_DOMAIN_ID={0:?} is not a domain id: use an integer 0..=232 (RTPS ports limit it), or unset it for 0")]
    BadDomainId(String),
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` has a value we cannot honour.
    #[error("ROS_AUTOMATIC_DISCOVERY_RANGE={0:?} is not supported: use LOCALHOST (loopback only), SUBNET or SYSTEM_DEFAULT (all interfaces); OFF cannot be honoured by RustDDS")]
    BadDiscoveryRange(String),
    /// RustDDS could not create the participant.
    #[error("creating the DDS participant on domain {domain} failed: {why} (is another process holding every participant port of this domain?)")]
    Participant {
        /// Domain id.
        domain: u16,
        /// What RustDDS said.
        why: String,
    },
}

/// How to join DDS.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DdsOptions {
    /// Domain id.
    pub domain_id: u16,
    /// Restrict discovery and traffic to 127.0.0.1.
    pub localhost_only: bool,
}

/// The largest domain id whose RTPS ports fit (7400 + 250 * id + offsets).
pub const MAX_DOMAIN_ID: u16 = 232;

impl DdsOptions {
    /// From the environment (`ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`).
    pub fn from_env() -> Result<DdsOptions, ContextError> {
        Self::from_vars(
            std::env::var("ROS_DOMAIN_ID").ok().as_deref(),
            std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .ok()
                .as_deref(),
        )
    }

    /// From the two variables' values.
    pub fn from_vars(
        domain: Option<&str>,
        range: Option<&str>,
    ) -> Result<DdsOptions, ContextError> {
        let domain_id = match domain.map(str::trim) {
            None | Some("") => 0,
            Some(s) => s
                .parse::<u16>()
                .ok()
                .filter(|d| *d <= MAX_DOMAIN_ID)
                .ok_or_else(|| ContextError::BadDomainId(s.into()))?,
        };
        let localhost_only = match range.map(|s| s.trim().to_ascii_uppercase()).as_deref() {
            None | Some("") | Some("SUBNET") | Some("SYSTEM_DEFAULT") | Some("NOT_SET") => false,
            Some("LOCALHOST") => true,
            Some(_) => return Err(ContextError::BadDiscoveryRange(range.unwrap_or("").into())),
        };
        Ok(DdsOptions {
            domain_id,
            localhost_only,
        })
    }

    /// A one-line description for logs.
    pub fn describe(&self) -> String {
        format!(
            "DDS domain {}, {}",
            self.domain_id,
            if self.localhost_only {
                "loopback only (127.0.0.1)"
            } else {
                "all interfaces"
            }
        )
    }
}

/// Builds the participant and the ros2-client context.
pub fn create_context(opts: DdsOptions) -> Result<Context, ContextError> {
    let mut b = DomainParticipantBuilder::new(opts.domain_id);
    if opts.localhost_only {
        b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let dp = b.build().map_err(|e| ContextError::Participant {
        domain: opts.domain_id,
        why: format!("{e:?}"),
    })?;
    Context::from_domain_participant(dp).map_err(|e| ContextError::Participant {
        domain: opts.domain_id,
        why: format!("{e:?}"),
    })
}

/// The network interfaces of this process's network namespace, from
/// `/proc/self/net/dev`. (`/sys/class/net` is not a reliable answer: after
/// `unshare -n` without a fresh sysfs mount it still lists the host's
/// interfaces.)
pub fn network_interfaces() -> Vec<String> {
    let text = std::fs::read_to_string("/proc/self/net/dev").unwrap_or_default();
    let mut v: Vec<String> = text
        .lines()
        .skip(2)
        .filter_map(|l| l.split_once(':').map(|(n, _)| n.trim().to_string()))
        .collect();
    v.sort();
    v
}

/// True when this process is in a network namespace whose only interface is
/// `lo` (the tests refuse to open DDS sockets otherwise).
pub fn only_loopback_interface() -> bool {
    network_interfaces() == ["lo"]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn environment_is_honoured_and_checked() {
        let o = DdsOptions::from_vars(None, None).unwrap();
        assert_eq!((o.domain_id, o.localhost_only), (0, false));
        let o = DdsOptions::from_vars(Some("42"), Some("LOCALHOST")).unwrap();
        assert_eq!((o.domain_id, o.localhost_only), (42, true));
        let o = DdsOptions::from_vars(Some(""), Some("localhost")).unwrap();
        assert!(o.localhost_only);
        assert!(
            !DdsOptions::from_vars(None, Some("SUBNET"))
                .unwrap()
                .localhost_only
        );
        assert!(matches!(
            DdsOptions::from_vars(Some("233"), None),
            Err(ContextError::BadDomainId(_))
        ));
        assert!(matches!(
            DdsOptions::from_vars(Some("x"), None),
            Err(ContextError::BadDomainId(_))
        ));
        let e = DdsOptions::from_vars(None, Some("OFF")).unwrap_err();
        assert!(e.to_string().contains("LOCALHOST"), "{e}");
    }
}
