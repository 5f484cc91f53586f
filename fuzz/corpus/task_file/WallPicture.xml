<Action name="Take image" lambda="0.2" time="1, 0.5" description="Reservation turns the PTU towards the image centre, which it then aims at from where the robot really stands; the picture is kept for stitching (§7.2.2)" version="1">
  <Plan>
    <Parameter type="Integer" value="0" name="segment" description="the wall segment"/>
    <Parameter type="Integer" value="0" name="var_index" description="place of the picture in the grid"/>
    <Parameter type="Double" value="0" name="var_x" description="the picture's centre on the wall [m]"/>
    <Parameter type="Double" value="0" name="var_y" description="the picture's centre on the wall [m]"/>
    <Parameter type="Double" value="1" name="var_z" description="the picture's centre on the wall [m]"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="ptu_point_at" category="ptu" id="3">
      <Parameter type="Double" value="var_x" name="x"/>
      <Parameter type="Double" value="var_y" name="y"/>
      <Parameter type="Double" value="var_z" name="z"/>
    </SingleTask>
    <SingleTask name="take_picture" category="ptu" id="1">
      <Parameter type="Integer" value="segment" name="segment"/>
      <Parameter type="Integer" value="var_index" name="index"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="3" ToPos="1"/>
      <Connect From="3" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
