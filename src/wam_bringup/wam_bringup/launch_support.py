"""What the launch files share: a LaunchDescription built from a profile (wam_bringup.profiles).

`ros2 launch` and the `cell` launcher thus start the same nodes with the same parameters.
"""

from wam_bringup.profiles import load_profile


def profile_nodes(profile_name: str) -> list:
    """launch_ros Node actions for every node of a profile."""
    from launch_ros.actions import Node

    return [
        Node(
            package=spec.package,
            executable=spec.executable,
            name=spec.name,
            namespace=spec.namespace,
            parameters=[spec.parameters] if spec.parameters else [],
            remappings=list(spec.remappings.items()),
            output='screen',
        )
        for spec in load_profile(profile_name).nodes
    ]


def profile_launch_description(default_profile: str):
    """A LaunchDescription with a `profile` argument (name or YAML path) defaulting to default_profile."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration

    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'profile',
                default_value=default_profile,
                description='profile name in share/wam_bringup/config or a YAML path',
            ),
            OpaqueFunction(function=lambda context: profile_nodes(LaunchConfiguration('profile').perform(context))),
        ]
    )
