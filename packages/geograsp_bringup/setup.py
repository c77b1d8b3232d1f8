from setuptools import find_packages, setup

package_name = "geograsp_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["fastdds_profile.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="geograsp team",
    maintainer_email="geograsp@example.com",
    description=(
        "The runner (run.py), the launch layer, the geograsp command line and its calibration"
        " commands."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "geograsp = geograsp_bringup.cli:main",
        ],
        "geograsp.calibrate": [
            "kinematics = geograsp_bringup.calibration_cli:register_kinematics",
            "gravity = geograsp_bringup.calibration_cli:register_gravity",
        ],
    },
)
