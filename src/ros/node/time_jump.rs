//! ROS time jumping back under `use_sim_time` (a bag replayed again with
//! `/clock`, a simulator reset), detected as rclcpp's `TimeSource` jump
//! handlers see it: any backward step of the ROS clock between two looks.
//! tf2's buffer and robot_localization clear their state on such a jump;
//! the node rebuilds its navigator ([`super::managed::ManagedNode::reset_on_time_jump`]).

/// Watches the ROS clock for backward steps.
#[derive(Clone, Debug, Default)]
pub struct ClockWatch {
    last_ns: Option<i64>,
}

impl ClockWatch {
    /// Looks at the clock; `Some(ns)`: it went back by `ns` since the last look.
    pub fn observe(&mut self, now_ns: i64) -> Option<i64> {
        let back = match self.last_ns {
            Some(last) if now_ns < last => Some(last - now_ns),
            _ => None,
        };
        self.last_ns = Some(now_ns);
        back
    }

    /// Forgets the last look (the clock source changed).
    pub fn forget(&mut self) {
        self.last_ns = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_backward_steps_are_jumps() {
        let mut w = ClockWatch::default();
        assert_eq!(w.observe(5_000), None);
        assert_eq!(w.observe(5_000), None);
        assert_eq!(w.observe(9_000), None);
        assert_eq!(w.observe(8_999), Some(1));
        assert_eq!(w.observe(0), Some(8_999));
        assert_eq!(w.observe(10), None);
        w.forget();
        assert_eq!(w.observe(3), None);
    }
}
