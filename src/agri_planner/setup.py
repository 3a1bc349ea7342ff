"""Package setup for agri_planner (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "agri_planner"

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
    description="Leader path planning: field model, boustrophedon coverage route, improved APF with loop force, A* baseline, time law.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "planner_node = agri_planner.planner_node:main",
            "plan = agri_planner.cli:main"
        ],
    },
)
