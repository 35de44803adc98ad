<launch>
  <!-- Replays a bag through the nodelet and shows RGB, dense depth and the cloud in rviz.
         roslaunch endoddc replay.launch bag:=/path/demo.bag          (rviz:=false for headless) -->
  <arg name="bag" doc="the bag to play"/>
  <arg name="rate" default="1.0" doc="playback rate"/>
  <arg name="rviz" default="true"/>
  <arg name="weights" default=""/>
  <arg name="device" default=""/>
  <arg name="sparse_input" default=""/>
  <param name="use_sim_time" value="true"/>
  <node pkg="rosbag" type="play" name="player" args="--clock --quiet --delay 1 --rate $(arg rate) $(arg bag)" required="true"/>
  <include file="$(find endoddc)/launch/endoddc.launch">
    <arg name="weights" value="$(arg weights)"/>
    <arg name="device" value="$(arg device)"/>
    <arg name="sparse_input" value="$(arg sparse_input)"/>
  </include>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find endoddc)/rviz/endoddc.rviz"/>
</launch>
