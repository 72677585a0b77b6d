"""Package layout (pip and colcon's ament_python both run this); metadata is in pyproject.toml.

sim/ and calibration/ sit at the top level of the repo (the ROS package layout) but install
under prefixed names, `slotlifter_sim` and `slotlifter_calibration`, so that they cannot clash
with other packages called `sim` or `calibration`.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "slotlifter_node"
RENAMED = {"slotlifter_sim": "sim", "slotlifter_calibration": "calibration"}


def renamed_packages() -> list[str]:
    packages = []
    for name, folder in RENAMED.items():
        packages.append(name)
        packages += [f"{name}.{sub}" for sub in find_packages(where=folder)]
    return packages


setup(
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]) + renamed_packages(),
    package_dir={PACKAGE: PACKAGE, **RENAMED},
    package_data={"slotlifter_calibration": ["rigs/*.yaml", "boards/*.yaml"], PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.py") + glob("launch/*.yaml")),
        (f"share/{PACKAGE}/launch/params", glob("launch/params/*.yaml")),
        (f"share/{PACKAGE}/msgs/msg", glob("msgs/msg/*.msg")),
        (f"share/{PACKAGE}/calibration/rigs", glob("calibration/rigs/*.yaml")),
    ],
)
