"""ament_python package: `colcon build` installs it so `ros2 run impetus_ros sim_node` finds it."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = "impetus_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={"impetus_ros": ["bench/results/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", [f for f in glob("config/*") if os.path.isfile(f)]),
        ("share/" + package_name + "/config/meshes", glob("config/meshes/*.stl")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    extras_require={"foxglove": ["foxglove-sdk==0.30.3"]},
    zip_safe=False,
    maintainer="impetus_ros developers",
    maintainer_email="dev@impetus-ros.invalid",
    description="Real-time GPU particle / granular simulator (NVIDIA Warp) on a ROS 2 graph.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = impetus_ros.ros.sim_node:main",
            "ball_driver = impetus_ros.ros.ball_driver:main",
            "impetus-record = impetus_ros.bag.recorder:main",
            "impetus-bag = impetus_ros.bag.cli:main",
            "impetus-sim = impetus_ros.physics.cli:main",
            "impetus-foxglove = impetus_ros.foxglove.cli:main",
        ],
    },
)
