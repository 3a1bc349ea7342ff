"""Package setup for agri_smc_controller (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "agri_smc_controller"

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
    description="Translational and attitude sliding-mode control per drone, with a cascaded PID baseline.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller_node = agri_smc_controller.controller_node:main",
            "controller_container = agri_smc_controller.container_node:main"
        ],
    },
)
