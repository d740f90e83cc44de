from setuptools import find_packages, setup

package_name = "iiwa_sim"


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="RCM planner maintainers",
    maintainer_email="maintainers@rcm-planner.org",
    description="MuJoCo simulation of the KUKA LBR iiwa 7 with a needle tool, as a ROS 2 node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = iiwa_sim.nodes:sim_node",
        ],
    },
)
