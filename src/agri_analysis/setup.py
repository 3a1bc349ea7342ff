"""Package setup for agri_analysis (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "agri_analysis"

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
    description="Bag replay, metrics and the mission report (Table 2 reproduction).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bag = agri_analysis.bag_cli:main",
            "report = agri_analysis.report_cli:main"
        ],
    },
)
