"""Example ROS 2 launch file: the pulsar-nav node in a robot's graph.

    ros2 launch launch_params/pulsar_nav.launch.py params:=launch_params/paper_quartet.yaml

pulsar-nav is a plain executable (not an ament package), so it is started
with ExecuteProcess; ROS arguments are passed as `--ros-args ...` exactly as
`ros2 run` would. See launch_params/LAUNCH.md and docs/ros2.md.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration


def generate_launch_description():
    params = LaunchConfiguration("params")
    ns = LaunchConfiguration("namespace")
    arrivals = LaunchConfiguration("arrivals_topic")
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value="launch_params/paper_quartet.yaml",
                              description="parameter file (node_name: ros__parameters: ...)"),
        DeclareLaunchArgument("namespace", default_value="/robot1"),
        DeclareLaunchArgument("arrivals_topic", default_value="/receiver/pulse_arrivals",
                              description="where the pulse receiver publishes PulseArrival"),
        DeclareLaunchArgument("binary", default_value="pulsar-nav"),
        # Keep DDS on this host unless you mean otherwise.
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        ExecuteProcess(
            cmd=[LaunchConfiguration("binary"), "node", "--ros-args",
                 "-r", ["__ns:=", ns],
                 "-r", ["pulse_arrivals:=", arrivals],
                 "--params-file", params,
                 "-p", "solver.alignment:=trailing"],
            output="screen",
            sigterm_timeout="5",
        ),
    ])
