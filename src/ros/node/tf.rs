//! `/tf` as robot_localization broadcasts it: one `frame_id → child_frame_id`
//! transform per fix, stamped with the fix's stamp, its translation the
//! fix's position and its rotation the fix's (identity) orientation. The
//! parent is the fix's own `header.frame_id`, so a relative fix is
//! broadcast under `relative_frame_id` ([`crate::params::NavSetup::frame_id_of`]).
//!
//! Only OK fixes are broadcast: a transform carries no covariance, so a TF
//! listener could not tell a degraded fix from a good one (`~/fix` and
//! `~/odom` still carry degraded fixes with their covariance).

use crate::msg::convert::FixMessages;
use crate::msg::{NavFix, TFMessage, Transform, TransformStamped, Vector3};

/// The `/tf` message of one fix's messages, `None` unless the fix is OK.
pub fn transform_of(m: &FixMessages, child_frame_id: &str) -> Option<TFMessage> {
    if m.detail.status != NavFix::OK {
        return None;
    }
    let p = m.pose.as_ref()?;
    let pos = p.pose.pose.position;
    Some(TFMessage {
        transforms: vec![TransformStamped {
            header: p.header.clone(),
            child_frame_id: child_frame_id.to_string(),
            transform: Transform {
                translation: Vector3 {
                    x: pos.x,
                    y: pos.y,
                    z: pos.z,
                },
                rotation: p.pose.pose.orientation,
            },
        }],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, PoseWithCovarianceStamped, Quaternion, Time};

    fn messages(status: u8, frame_id: &str) -> FixMessages {
        let mut pose = PoseWithCovarianceStamped {
            header: Header {
                stamp: Time {
                    sec: 12,
                    nanosec: 345,
                },
                frame_id: frame_id.into(),
            },
            ..Default::default()
        };
        pose.pose.pose.position.x = 1.5e11;
        pose.pose.pose.position.y = -2.0;
        pose.pose.pose.position.z = 3.25;
        FixMessages {
            detail: NavFix {
                status,
                ..Default::default()
            },
            pose: Some(pose),
            odom: None,
        }
    }

    #[test]
    fn an_ok_fix_is_one_transform_equal_to_it() {
        let m = messages(NavFix::OK, "icrs_first_reception");
        let tf = transform_of(&m, "receiver").unwrap();
        assert_eq!(tf.transforms.len(), 1);
        let t = &tf.transforms[0];
        assert_eq!(t.header, m.pose.as_ref().unwrap().header);
        assert_eq!(t.header.frame_id, "icrs_first_reception");
        assert_eq!(t.child_frame_id, "receiver");
        assert_eq!(
            (
                t.transform.translation.x,
                t.transform.translation.y,
                t.transform.translation.z
            ),
            (1.5e11, -2.0, 3.25)
        );
        assert_eq!(t.transform.rotation, Quaternion::default());
    }

    #[test]
    fn degraded_and_invalid_fixes_are_not_broadcast() {
        assert!(transform_of(&messages(NavFix::DEGRADED, "icrs"), "receiver").is_none());
        let mut invalid = messages(NavFix::INVALID, "icrs");
        assert!(transform_of(&invalid, "receiver").is_none());
        invalid.detail.status = NavFix::OK;
        invalid.pose = None;
        assert!(transform_of(&invalid, "receiver").is_none());
    }
}
