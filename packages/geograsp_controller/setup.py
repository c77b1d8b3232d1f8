from setuptools import find_packages, setup

package_name = 'geograsp_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='geograsp team',
    maintainer_email='geograsp@example.com',
    description='Geometric controller, Sarcos kinematics, estimator, task state machine, controller node and the geograsp CLI.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'geograsp_controller = geograsp_controller.controller_node:main',
            'recorder = geograsp_controller.recorder_node:main',
            'geograsp = geograsp_controller.cli:main',
        ],
        'geograsp.calibrate': [
            'kinematics = geograsp_controller.calibration_cli:register_kinematics',
            'gravity = geograsp_controller.calibration_cli:register_gravity',
        ],
    },
)
