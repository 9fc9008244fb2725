<library path="@PACKAGE@">
  <class name="@PACKAGE@/@CLASS@" type="@PACKAGE@::@CLASS@" base_class_type="controller_interface::ControllerInterface">
    <description>tarek's @NAME@ block (generated from @CONFIG@) as a ros2_control effort controller</description>
  </class>
</library>
