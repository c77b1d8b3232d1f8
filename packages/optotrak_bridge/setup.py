from setuptools import find_packages, setup

package_name = "optotrak_bridge"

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
        "Simulated OPTOTRAK motion tracker: stick markers with noise, latency and occlusion;"
        " publishes marker frames and the object pose."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "optotrak_bridge = optotrak_bridge.bridge_node:main",
        ],
        "geograsp.calibrate": [
            "collect = optotrak_bridge.calibration_cli:register_collect",
        ],
    },
)
