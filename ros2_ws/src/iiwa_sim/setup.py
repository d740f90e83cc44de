import os

from setuptools import find_packages, setup

package_name = 'iiwa_sim'


def tree(src, dst):
    """data_files entries for every file under src, keeping its sub-directories."""
    return [
        (os.path.normpath(os.path.join(dst, os.path.relpath(root, src))),
         [os.path.join(root, f) for f in sorted(files)])
        for root, _, files in sorted(os.walk(src)) if files
    ]


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *tree('models', 'share/' + package_name + '/models'),
        *tree('config', 'share/' + package_name + '/config'),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='RCM planner maintainers',
    maintainer_email='maintainers@rcm-planner.org',
    description='MuJoCo simulation of the KUKA LBR iiwa 7 with a needle tool, as a ROS 2 node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = iiwa_sim.sim_node:main',
        ],
    },
)
