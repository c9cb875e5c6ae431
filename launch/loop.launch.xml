<!-- The loop of any system: the feedforward and the plant simulator (loop.launch.py has
     the same arguments, and takes the plant's mismatch inline as well).

     ros2 launch ul_inverse loop.launch.xml system:=overhead_crane sim_time:=true
         plant_params:=MISMATCH.yaml namespace:=crane

     plant_params: a ROS parameter file for the plant only: its model mismatch (m: 110.0)
     and other plant settings (initial_offset, duration, wait_for_goals, gains); the
     default is the system's shipped file, the nominal model (no mismatch). A system given
     as a model file needs plant_params (and params_file) set, e.g. to that model's file. -->
<launch>
  <arg name="system" default="overhead_crane" description="a built-in system or a model file"/>
  <arg name="sim_time" default="true"
       description="the plant owns the clock (lockstep) and the feedforward follows it"/>
  <arg name="params_file" default="$(find-pkg-share ul_inverse)/config/$(var system).yaml"
       description="a ROS parameter file for both nodes"/>
  <arg name="plant_params" default="$(var params_file)"
       description="a ROS parameter file for the plant: its model mismatch"/>
  <arg name="namespace" default="" description="namespace of both nodes"/>
  <group>
    <push-ros-namespace namespace="$(var namespace)"/>
    <node pkg="ul_inverse" exec="feedforward" name="feedforward" output="screen">
      <param from="$(var params_file)"/>
      <param name="system" value="$(var system)"/>
      <param name="use_sim_time" value="$(var sim_time)"/>
    </node>
    <node pkg="ul_inverse" exec="plant" name="plant" output="screen" on_exit="shutdown">
      <param from="$(var params_file)"/>
      <param from="$(var plant_params)"/>
      <param name="system" value="$(var system)"/>
      <param name="sim_time" value="$(var sim_time)"/>
    </node>
  </group>
</launch>
