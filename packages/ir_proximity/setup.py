from setuptools import find_packages, setup

package_name = "ir_proximity"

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
        "Fingertip infrared proximity sensors: physical sensor model, thesis calibration and"
        " object localization."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "ir_proximity = ir_proximity.ir_node:main",
        ],
        "geograsp.calibrate": [
            "ir = ir_proximity.calibration_cli:register_ir",
            "albedo = ir_proximity.calibration_cli:register_albedo",
        ],
    },
)
