"""Package setup for agri_sim (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "agri_sim"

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
    description="Fleet quadrotor dynamics simulator (paper model, wind, payload depletion, lockstep clock) and a MAVLink vehicle endpoint.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = agri_sim.sim_node:main",
            "mavlink_vehicle = agri_sim.mavlink_vehicle_node:main"
        ],
    },
)
