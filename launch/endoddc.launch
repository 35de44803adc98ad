<launch>
  <!-- Dense depth on the robot: a nodelet manager and the endoddc/depth_completion nodelet.
       With no arguments: the shipped model on the CPU, in the root namespace:
         in:  rgb/image_rect_color, rgb/camera_info, sparse_depth/image_rect (or sparse_points)
         out: dense_depth/image_rect, dense_depth/camera_info, dense_depth/points, endoddc/stats
       roslaunch endoddc endoddc.launch camera:=endoscope weights:=$(find my_models)/colon.safetensors device:=cuda
       An argument left empty keeps the configuration file's value (README, "Parameters"). -->
  <arg name="config" default="$(find endoddc)/config/endoddc.yaml" doc="nodelet configuration (YAML)"/>
  <arg name="camera" default="" doc="namespace of the inputs and outputs (e.g. endoscope); empty = the launch's own"/>
  <arg name="weights" default="" doc="safetensors weights: an absolute path or package://PKG/PATH (or a find substitution); empty = the config's"/>
  <arg name="device" default="" doc="cpu | cuda | cuda:N; empty = the config's"/>
  <arg name="allow_cpu_fallback" default="" doc="true | false: run fp32 on the CPU when the CUDA device is missing; empty = the config's"/>
  <arg name="sparse_input" default="" doc="image | points; empty = the config's"/>
  <arg name="image_transport" default="raw" doc="image_transport plugin of the colour image (raw, compressed, ...)"/>
  <arg name="depth_image_transport" default="raw" doc="image_transport plugin of the sparse depth image (raw, compressedDepth, ...)"/>
  <arg name="rgb" default="rgb/image_rect_color"/>
  <arg name="camera_info" default="rgb/camera_info"/>
  <arg name="sparse_depth" default="sparse_depth/image_rect"/>
  <arg name="sparse_points" default="sparse_points"/>
  <arg name="manager" default="endoddc_manager"/>
  <arg name="start_manager" default="true"/>
  <arg name="num_worker_threads" default="4" doc="the manager's callback threads (completion runs on the nodelet's own thread)"/>

  <include if="$(eval arg('camera') != '')" ns="$(arg camera)" file="$(dirname)/depth_completion_nodes.launch" pass_all_args="true"/>
  <include unless="$(eval arg('camera') != '')" file="$(dirname)/depth_completion_nodes.launch" pass_all_args="true"/>
</launch>
