"""Package setup for agri_bringup (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "agri_bringup"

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
    description="Fleet bring-up: shell scripts, parameter files, the MCAP recorder, the demo and mission lifecycle.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder_node = agri_bringup.recorder_node:main",
            "mission_node = agri_bringup.mission_node:main",
            "lockstep_fleet = agri_bringup.lockstep_fleet_node:main",
        ],
    },
)
