// emtc_tf_relay: the baseline of the node benchmark (bench/run_ros_bench.sh compare): what a
// competent user writes to pass a tracker's tf through a node without emtc. roscpp, one thread
// (ros::spin, as correction_node), tf_raw subscribed with the correction node's queue and
// transport hints (100, tcpNoDelay), each message republished as it came on tf (queue 100):
// the shared pointer itself, so roscpp serialises the same TFMessage once.
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>

int main(int argc, char** argv) {
  ros::init(argc, argv, "emtc_tf_relay");
  ros::NodeHandle nh;
  ros::Publisher pub = nh.advertise<tf2_msgs::TFMessage>("tf", 100);
  ros::Subscriber sub = nh.subscribe<tf2_msgs::TFMessage>(
      "tf_raw", 100, [&pub](const tf2_msgs::TFMessage::ConstPtr& m) { pub.publish(m); }, ros::VoidConstPtr(),
      ros::TransportHints().tcpNoDelay());
  ros::spin();
  return 0;
}
