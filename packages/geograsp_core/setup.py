from glob import glob

from setuptools import find_packages, setup

package_name = "geograsp_core"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # the arm model, node parameters and scenarios (found here by config_paths in an install
        # space)
        ("share/" + package_name + "/config", glob("../../config/*.yaml")),
        ("share/" + package_name + "/config/scenarios", glob("../../config/scenarios/*.yaml")),
        (
            "share/" + package_name + "/config/scenarios/csv",
            glob("../../config/scenarios/csv/*.csv"),
        ),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="geograsp team",
    maintainer_email="geograsp@example.com",
    description=(
        "The geograsp algorithms without ROS: arm model, kinematics, dynamics, surfaces,"
        " scenarios, lockstep schedule, calibration, errors."
    ),
    license="Apache-2.0",
)
