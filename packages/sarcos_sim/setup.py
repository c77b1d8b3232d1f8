from setuptools import find_packages, setup

package_name = "sarcos_sim"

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
    maintainer="geograsp team",
    maintainer_email="geograsp@example.com",
    description=(
        "Simulated Sarcos Dextrous Arm cell: joint servo, hand, scripted object motion; publishes"
        " joint states and object ground truth."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sarcos_sim = sarcos_sim.sim_node:main",
        ],
        "geograsp.calibrate": [
            "collect-torques = sarcos_sim.calibration_cli:register_collect_torques",
        ],
    },
)
