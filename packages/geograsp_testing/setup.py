from setuptools import find_packages, setup

package_name = "geograsp_testing"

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
        "Integration tests over topics: isolated ROS domains, a probe node, node processes, a"
        " lockstep probe; a pytest plugin."
    ),
    license="Apache-2.0",
    entry_points={
        "pytest11": [
            "geograsp = geograsp_testing.plugin",
        ],
    },
)
