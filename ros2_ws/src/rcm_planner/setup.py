from glob import glob

from setuptools import find_packages, setup

package_name = "rcm_planner"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # Globs, so a missing config/ or launch/ file never breaks the build.
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="RCM planner maintainers",
    maintainer_email="maintainers@rcm-planner.org",
    description="Sampling-based joint-space planning for the KUKA iiwa under an RCM constraint.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "rcm = rcm_planner.cli:main",
            "planner_node = rcm_planner.nodes:planner_node",
            "recorder_node = rcm_planner.nodes:recorder_node",
            "live_view = rcm_planner.nodes:live_view",
        ],
    },
)
