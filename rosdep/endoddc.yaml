# rosdep rules for every key package.xml names, on Debian 12 (bookworm), which ships ROS 1 itself
# (under /usr, not /opt/ros): the ROS apt repository's rules map the ROS keys to ros-noetic-*
# packages that Debian does not have. Use them with rosdep:
#   echo "yaml file://$PWD/rosdep/endoddc.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/30-endoddc.list
#   rosdep update && rosdep install --from-paths . --ignore-src -y
# scripts/install_deps.sh reads the same file without rosdep. One key per line, in flow style, so
# that a shell can read it; every key here is named by package.xml and every key of package.xml is
# here (test: dependencies_match_package_xml).
catkin: {debian: {bookworm: [catkin]}}
message_generation: {debian: {bookworm: [ros-message-generation, python3-genmsg, python3-gencpp]}}
message_runtime: {debian: {bookworm: [ros-message-runtime]}}
roscpp: {debian: {bookworm: [libroscpp-dev]}}
roslib: {debian: {bookworm: [libroslib-dev]}}
nodelet: {debian: {bookworm: [libnodeletlib-dev, libnodelet-dev, libnodeletlib-tools]}}
pluginlib: {debian: {bookworm: [pluginlib-dev]}}
std_msgs: {debian: {bookworm: [libstd-msgs-dev, ros-std-msgs]}}
sensor_msgs: {debian: {bookworm: [libsensor-msgs-dev]}}
geometry_msgs: {debian: {bookworm: [libgeometry-msgs-dev]}}
diagnostic_msgs: {debian: {bookworm: [libdiagnostic-msgs-dev]}}
image_transport: {debian: {bookworm: [libimage-transport-dev]}}
message_filters: {debian: {bookworm: [libmessage-filters-dev]}}
tf2: {debian: {bookworm: [libtf2-dev]}}
tf2_ros: {debian: {bookworm: [libtf2-ros-dev]}}
tf2_msgs: {debian: {bookworm: [libtf2-msgs-dev]}}
tf2_sensor_msgs: {debian: {bookworm: [libtf2-sensor-msgs-dev]}}
pcl_conversions: {debian: {bookworm: [libpcl-conversions-dev]}}
diagnostic_updater: {debian: {bookworm: [libdiagnostic-updater-dev]}}
dynamic_reconfigure: {debian: {bookworm: [libdynamic-reconfigure-config-init-mutex-dev, python3-dynamic-reconfigure]}}
rosbag: {debian: {bookworm: [librosbag-dev, python3-rosbag]}}
# Debian's libtorch-dev is built with c10d's Gloo process groups, whose headers include gloo's.
libtorch: {debian: {bookworm: [libtorch-dev, libgloo-dev]}}
boost: {debian: {bookworm: [libboost-dev]}}
cli11: {debian: {bookworm: [libcli11-dev]}}
yaml-cpp: {debian: {bookworm: [libyaml-cpp-dev]}}
nlohmann-json-dev: {debian: {bookworm: [nlohmann-json3-dev]}}
libhdf5-dev: {debian: {bookworm: [libhdf5-dev]}}
libopencv-dev: {debian: {bookworm: [libopencv-dev]}}
libpcl-all-dev: {debian: {bookworm: [libpcl-dev]}}
roslaunch: {debian: {bookworm: [python3-roslaunch, rosout, rospack-tools, python3-rosparam]}}
rviz: {debian: {bookworm: [rviz]}}
gtest: {debian: {bookworm: [libgtest-dev]}}
rostest: {debian: {bookworm: [python3-rostest, librostest-dev]}}
depth_image_proc: {debian: {bookworm: [libdepth-image-proc-dev]}}
rosgraph_msgs: {debian: {bookworm: [libros-rosgraph-msgs-dev]}}
# torchrun, which the distributed trainer's tests start their ranks with.
python3-torch: {debian: {bookworm: [python3-torch]}}
