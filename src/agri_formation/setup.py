"""Package setup for agri_formation (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "agri_formation"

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
    description="Formation fan-out: per-drone offset trajectories clear of obstacles and of each other, section control.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "formation_node = agri_formation.formation_node:main"
        ],
    },
)
