"""Launch the USV stack on a machine with a full ROS 2 Jazzy install (``ros2 launch``).

    ros2 launch usv_control usv_stack.launch.py [scenario:=/path/paper.yaml] \
        [namespace:=usv1] [controller:=rbf_ftfosmc] [simulate:=true] [record:=false] \
        [activate:=true] [observer:=false] [actuators:=false] [foxglove:=false] \
        [foxglove_port:=8765]

``simulate:=false`` leaves the simulator out so a real vessel driver (publishing
``nav_msgs/Odometry`` on ``odom`` and accepting ``geometry_msgs/Wrench`` on ``cmd_wrench``)
takes its place. ``observer:=true`` adds ``usv_observer`` (section ``usv_observer`` of the
scenario), which turns ``pose`` (``geometry_msgs/PoseWithCovarianceStamped`` from a motion-capture
or GNSS/INS driver, or the simulator's sensor model in pose mode) into ``odom``; nothing else may
then publish ``odom`` (docs/observer.md). The controller is a managed (lifecycle) node:
launch configures it, and activates it once it is inactive unless ``activate:=false`` (then an
operator runs ``ros2 lifecycle set /usv_controller activate``). ``actuators:=true`` adds
the thrust allocator ``usv_allocator`` (``cmd_wrench`` -> ``sensor_msgs/JointState`` on
``actuator_commands``), a managed node driven like the controller, and runs the simulator in
its ``actuators`` input mode; with ``simulate:=false`` a thruster-level vessel driver takes
``actuator_commands`` instead. Without ``ros2 launch`` (PyPI wheels) use ``usv bringup``
instead, which does the same (the allocator for a scenario with a ``usv_allocator`` section).
``foxglove:=true`` adds the live view ``usv_foxglove`` (Foxglove WebSocket on
127.0.0.1:``foxglove_port``; docs/live_view.md).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition


def generate_launch_description() -> LaunchDescription:
    """Simulator (optional), controller, trajectory, observer and recorder (optional)."""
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
        DeclareLaunchArgument("observer", default_value="false",
                              description="start usv_observer (pose in, odom out; the vessel "
                              "or simulator must then publish pose, not odom)"),
        DeclareLaunchArgument("activate", default_value="true",
                              description="activate the controller once configured (false: "
                              "it waits inactive, commanding nothing, for an operator)"),
        DeclareLaunchArgument("actuators", default_value="false",
                              description="thrust allocation to the actuators (usv_allocator; "
                              "the simulator in its actuators input mode)"),
        DeclareLaunchArgument("foxglove", default_value="false",
                              description="start usv_foxglove, the live view (Foxglove "
                              "WebSocket, this computer only)"),
        DeclareLaunchArgument("foxglove_port", default_value="8765",
                              description="TCP port of the live view"),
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
    # the thrust allocator (actuators:=true): managed, configured and activated the same way
    with_actuators = IfCondition(LaunchConfiguration("actuators"))
    allocator = LifecycleNode(
        package="usv_control", executable="usv_allocator", name="usv_allocator",
        namespace=namespace, output="screen", parameters=[scenario, {"autostart": False}],
        condition=with_actuators)
    configure_allocator = EmitEvent(
        event=ChangeState(lifecycle_node_matcher=matches_action(allocator),
                          transition_id=Transition.TRANSITION_CONFIGURE),
        condition=with_actuators)
    activate_allocator = RegisterEventHandler(
        OnStateTransition(
            target_lifecycle_node=allocator, start_state="configuring", goal_state="inactive",
            handle_once=True,
            entities=[EmitEvent(event=ChangeState(
                lifecycle_node_matcher=matches_action(allocator),
                transition_id=Transition.TRANSITION_ACTIVATE))]),
        condition=IfCondition(PythonExpression([
            "'", LaunchConfiguration("actuators"), "'.lower() == 'true' and '",
            LaunchConfiguration("activate"), "'.lower() == 'true'"])))
    input_mode = PythonExpression(["'actuators' if '", LaunchConfiguration("actuators"),
                                   "'.lower() == 'true' else 'body_wrench'"])
    nodes = [
        Node(package="usv_control", executable="usv_simulator", name="usv_simulator",
             namespace=namespace, parameters=[scenario, {"input_mode": input_mode}],
             output="screen", condition=IfCondition(LaunchConfiguration("simulate"))),
        controller,
        allocator,
        Node(package="usv_control", executable="usv_trajectory", name="usv_trajectory",
             namespace=namespace, parameters=[scenario], output="screen"),
        Node(package="usv_control", executable="usv_observer", name="usv_observer",
             namespace=namespace, parameters=[scenario], output="screen",
             condition=IfCondition(LaunchConfiguration("observer"))),
        Node(package="usv_control", executable="usv_recorder", name="usv_recorder",
             namespace=namespace, output="screen",
             condition=IfCondition(LaunchConfiguration("record"))),
        Node(package="usv_control", executable="usv_foxglove", name="usv_foxglove",
             namespace=namespace, output="screen",
             parameters=[scenario, {"port": LaunchConfiguration("foxglove_port")}],
             condition=IfCondition(LaunchConfiguration("foxglove"))),
    ]
    return LaunchDescription(args + [activate, activate_allocator] + nodes
                             + [configure, configure_allocator])
