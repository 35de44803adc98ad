<library path="lib/libendoddc_nodelet">
  <class name="endoddc/depth_completion" type="endoddc_ros::DepthCompletionNodelet" base_class_type="nodelet::Nodelet">
    <description>
      Dense metric depth from endoscope colour images and sparse depth (EndoDDC), with a coloured
      point cloud, per-frame statistics and diagnostics.
    </description>
  </class>
</library>
