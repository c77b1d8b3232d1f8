from setuptools import find_packages, setup

package_name = "geograsp_evaluation"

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
        "Headless Monte Carlo evaluation of the grasping task: in-process trials, randomized"
        " families, reports."
    ),
    license="Apache-2.0",
    entry_points={
        "geograsp.commands": [
            "evaluate = geograsp_evaluation.cli:register_evaluate",
        ],
    },
)
