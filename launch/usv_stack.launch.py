"""Launch the USV stack on a machine with a full ROS 2 Jazzy install (``ros2 launch``).

    ros2 launch usv_control usv_stack.launch.py [scenario:=/path/paper.yaml] \
        [namespace:=usv1] [controller:=rbf_ftfosmc] [simulate:=true] [record:=false] \
        [activate:=true]

``simulate:=false`` leaves the simulator out so a real vessel driver (publishing
``nav_msgs/Odometry`` on ``odom`` and accepting ``geometry_msgs/Wrench`` on ``cmd_wrench``)
takes its place. The controller is a managed (lifecycle) node: launch configures it, and
activates it once it is inactive unless ``activate:=false`` (then an operator runs
``ros2 lifecycle set /usv_controller activate``). Without ``ros2 launch`` (PyPI wheels) use
``usv bringup`` instead, which does the same.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition


def generate_launch_description() -> LaunchDescription:
    """Simulator (optional), controller, trajectory and recorder (optional)."""
    share = get_package_share_directory("usv_control")
    default_scenario = os.path.join(share, "config", "scenarios", "paper.yaml")
    scenario = LaunchConfiguration("scenario")
    namespace = LaunchConfiguration("namespace")
    args = [
        DeclareLaunchArgument("scenario", default_value=default_scenario,
                              description="parameter file (node_name: ros__parameters: layout)"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of every node, e.g. usv1"),
        DeclareLaunchArgument("controller", default_value="rbf_ftfosmc",
                              description="rbf_ftfosmc, ftfosmc, afntsmc or nftsmc"),
        DeclareLaunchArgument("simulate", default_value="true",
                              description="start usv_simulator (false: a real vessel driver)"),
        DeclareLaunchArgument("record", default_value="false",
                              description="record every topic with usv_recorder"),
        DeclareLaunchArgument("activate", default_value="true",
                              description="activate the controller once configured (false: "
                              "it waits inactive, commanding nothing, for an operator)"),
    ]
    # managed: launch drives the transitions, whatever autostart the scenario file sets
    controller = LifecycleNode(
        package="usv_control", executable="usv_controller", name="usv_controller",
        namespace=namespace, output="screen",
        parameters=[scenario, {"controller": LaunchConfiguration("controller"),
                               "autostart": False}])
    configure = EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(controller),
                                            transition_id=Transition.TRANSITION_CONFIGURE))
    activate = RegisterEventHandler(
        OnStateTransition(
            target_lifecycle_node=controller, start_state="configuring", goal_state="inactive",
            handle_once=True,  # an operator's later deactivate is not undone
            entities=[EmitEvent(event=ChangeState(
                lifecycle_node_matcher=matches_action(controller),
                transition_id=Transition.TRANSITION_ACTIVATE))]),
        condition=IfCondition(LaunchConfiguration("activate")))
    nodes = [
        Node(package="usv_control", executable="usv_simulator", name="usv_simulator",
             namespace=namespace, parameters=[scenario], output="screen",
             condition=IfCondition(LaunchConfiguration("simulate"))),
        controller,
        Node(package="usv_control", executable="usv_trajectory", name="usv_trajectory",
             namespace=namespace, parameters=[scenario], output="screen"),
        Node(package="usv_control", executable="usv_recorder", name="usv_recorder",
             namespace=namespace, output="screen",
             condition=IfCondition(LaunchConfiguration("record"))),
    ]
    return LaunchDescription(args + [activate] + nodes + [configure])
