<?xml version="1.0"?>
<package format="3">
  <name>emtc</name>
  <version>0.1.0</version>
  <description>
    Electromagnetic tracker calibration: header-only C++17 (Eigen) fitting of polynomial position and
    orientation corrections to a calibration table (after V. Kindratenko, "Calibration of
    electromagnetic tracking devices"), command-line tools to fit and evaluate calibrations, a
    dipole-model tracker simulator, and a nodelet that corrects a tracker's tf frames.
  </description>
  <maintainer email="emtc@example.org">emtc maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>roscpp</depend>
  <depend>roslib</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>tf2</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>diagnostic_updater</depend>
  <depend>urdfdom</depend>
  <depend>rosbag_storage</depend>
  <depend>visualization_msgs</depend>

  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>

  <export>
    <build_type>catkin</build_type>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
