from setuptools import find_packages, setup

package_name = "geograsp_controller"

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
        "The geometric controller, the replanners, the object estimator, the task and its control"
        " cycle, and the controller node."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "geograsp_controller = geograsp_controller.controller_node:main",
        ],
    },
)
