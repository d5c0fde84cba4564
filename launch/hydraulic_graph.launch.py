"""ros2 launch hydraulic_ros hydraulic_graph.launch.py [lockstep:=true]

plant_sim + friction_estimator + smc_controller with the package's default
parameter files (config/hydraulic_ros.yaml, config/smc_controller.yaml).
Without a ROS install use ``hydraulic-launch`` (same graph)."""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("hydraulic_ros")
    files = [os.path.join(share, "config", "hydraulic_ros.yaml"), os.path.join(share, "config", "smc_controller.yaml")]
    lockstep = LaunchConfiguration("lockstep")
    nodes = [DeclareLaunchArgument("lockstep", default_value="false", description="plant_sim in lockstep (sim time)")]
    for mode, cond in (("lockstep", IfCondition(lockstep)), ("realtime", UnlessCondition(lockstep))):
        sim = mode == "lockstep"
        nodes += [
            Node(package="hydraulic_ros", executable="plant_sim", parameters=[*files, {"clock_mode": mode}], condition=cond),
            Node(package="hydraulic_ros", executable="friction_estimator", parameters=[*files, {"use_sim_time": sim}], condition=cond),
            Node(package="hydraulic_ros", executable="smc_controller", parameters=[*files, {"use_sim_time": sim}], condition=cond),
        ]
    return LaunchDescription(nodes)
