//! Writes the ROS peer-test fixture (see `pulsar_nav::ros::fixture`).
//!
//! Usage: cargo run --release --example ros_fixture -- DIR [DURATION_S]

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = std::path::PathBuf::from(args.next().ok_or("usage: ros_fixture DIR [DURATION_S]")?);
    let duration: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(60.0);
    let (a, f) = pulsar_nav::ros::fixture::write_fixture(&dir, duration)?;
    println!("{}: {a} arrivals, {f} offline fixes", dir.display());
    Ok(())
}
