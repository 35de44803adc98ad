<launch>
  <!-- Dense depth on the robot: a nodelet manager and the endoddc/depth_completion nodelet.
       With no arguments: the shipped model on the CPU, in the root namespace:
         in:  /rgb/image_rect_color, /rgb/camera_info, /sparse_depth/image_rect (or /sparse_points)
         out: /dense_depth/image_rect, /dense_depth/camera_info, /dense_depth/points, /endoddc/stats
       roslaunch endoddc endoddc.launch weights:=/path/model.safetensors device:=cuda -->
  <arg name="config" default="$(find endoddc)/config/endoddc.yaml" doc="nodelet configuration (YAML)"/>
  <arg name="weights" default="" doc="safetensors weights; empty = the config's (the shipped model)"/>
  <arg name="device" default="" doc="cpu | cuda | cuda:N; empty = the config's"/>
  <arg name="allow_cpu_fallback" default="false" doc="run on the CPU when the CUDA device is missing"/>
  <arg name="sparse_input" default="" doc="image | points; empty = the config's"/>
  <arg name="rgb" default="rgb/image_rect_color"/>
  <arg name="camera_info" default="rgb/camera_info"/>
  <arg name="sparse_depth" default="sparse_depth/image_rect"/>
  <arg name="sparse_points" default="sparse_points"/>
  <arg name="manager" default="endoddc_manager"/>
  <arg name="start_manager" default="true"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>
  <node pkg="nodelet" type="nodelet" name="endoddc" args="load endoddc/depth_completion $(arg manager)"
        output="screen" required="true">
    <param name="config_file" value="$(arg config)"/>
    <param name="weights" value="$(arg weights)"/>
    <param name="device" value="$(arg device)"/>
    <param name="allow_cpu_fallback" value="$(arg allow_cpu_fallback)"/>
    <param name="sparse_input" value="$(arg sparse_input)"/>
    <remap from="rgb/image_rect_color" to="$(arg rgb)"/>
    <remap from="rgb/camera_info" to="$(arg camera_info)"/>
    <remap from="sparse_depth/image_rect" to="$(arg sparse_depth)"/>
    <remap from="sparse_points" to="$(arg sparse_points)"/>
  </node>
</launch>
