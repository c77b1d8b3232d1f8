from setuptools import find_packages, setup

package_name = "geograsp_ros"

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
        "What every geograsp node shares: node runtime, parameters, QoS, stamps, topic names, "
        "lockstep registration, ground-truth frames."
    ),
    license="Apache-2.0",
)
