"""Package setup for agri_mavlink_bridge (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "agri_mavlink_bridge"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="agri-swarm maintainers",
    maintainer_email="maintainers@agri-swarm.invalid",
    description="MAVLink 2 bridge between agri_msgs and ArduPilot Copter / PX4 flight controllers.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bridge_node = agri_mavlink_bridge.bridge_node:main"
        ],
    },
)
