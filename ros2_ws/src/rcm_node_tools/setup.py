from setuptools import find_packages, setup

package_name = "rcm_node_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["service_replies.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="RCM planner maintainers",
    maintainer_email="maintainers@rcm-planner.org",
    description="Signal-safe main loops and one-instance-per-domain checks for the rcm nodes.",
    license="Apache-2.0",
)
