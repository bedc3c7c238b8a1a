<?xml version="1.0"?>
<package format="3">
  <name>emtc</name>
  <version>0.1.0</version>
  <description>
    Electromagnetic tracker calibration: header-only C++17 (Eigen) fitting of polynomial position and
    orientation corrections to a calibration table (after V. Kindratenko, "Calibration of
    electromagnetic tracking devices"), with command-line tools to fit and evaluate calibrations.
  </description>
  <maintainer email="emtc@example.org">emtc maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>eigen</depend>
  <depend>yaml-cpp</depend>

  <test_depend>gtest</test_depend>

  <export>
    <build_type>catkin</build_type>
  </export>
</package>
