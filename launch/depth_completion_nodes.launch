<launch>
  <!-- The nodes of endoddc.launch, which includes this file in the camera namespace (or none) with
       all its arguments; launch endoddc.launch, not this file. -->
  <arg name="config"/>
  <arg name="camera"/>
  <arg name="weights"/>
  <arg name="device"/>
  <arg name="allow_cpu_fallback"/>
  <arg name="sparse_input"/>
  <arg name="image_transport"/>
  <arg name="depth_image_transport"/>
  <arg name="rgb"/>
  <arg name="camera_info"/>
  <arg name="sparse_depth"/>
  <arg name="sparse_points"/>
  <arg name="manager"/>
  <arg name="start_manager"/>
  <arg name="num_worker_threads"/>

  <node if="$(arg start_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen">
    <param name="num_worker_threads" value="$(arg num_worker_threads)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="endoddc" args="load endoddc/depth_completion $(arg manager)"
        output="screen" required="true">
    <param name="config_file" value="$(arg config)"/>
    <param if="$(eval arg('weights') != '')" name="weights" value="$(arg weights)"/>
    <param if="$(eval arg('device') != '')" name="device" value="$(arg device)"/>
    <param if="$(eval arg('allow_cpu_fallback') != '')" name="allow_cpu_fallback" type="bool" value="$(arg allow_cpu_fallback)"/>
    <param if="$(eval arg('sparse_input') != '')" name="sparse_input" value="$(arg sparse_input)"/>
    <param name="image_transport" value="$(arg image_transport)"/>
    <param name="depth_image_transport" value="$(arg depth_image_transport)"/>
    <remap from="rgb/image_rect_color" to="$(arg rgb)"/>
    <remap from="rgb/camera_info" to="$(arg camera_info)"/>
    <remap from="sparse_depth/image_rect" to="$(arg sparse_depth)"/>
    <remap from="sparse_points" to="$(arg sparse_points)"/>
  </node>
</launch>
