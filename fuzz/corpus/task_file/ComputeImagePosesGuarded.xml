<Action name="Compute image poses" objectID="1" lambda="0.2" time="0.5, 0.1" description="Computes where to take the pictures of a wall segment and adds a picture Action per location (Fig. 7.13)" version="1">
  <Plan>
    <Parameter type="Integer" value="0" name="segment" description="world-model id of the wall segment (the Task target)"/>
    <Parameter type="Double" value="0.2" name="var_overlapI" description="horizontal overlap"/>
    <Parameter type="Double" value="0.2" name="var_overlapJ" description="vertical overlap"/>
    <Parameter type="Double" value="1.5" name="var_distance" description="distance from the wall [m]"/>
    <Parameter type="String" value="WallPictureGuarded.xml" name="var_picture" description="PTU Action each location sends"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="texture_image_poses" category="any" id="1">
      <Parameter type="Integer" value="segment" name="segment"/>
      <Parameter type="Double" value="var_overlapI" name="overlap_i"/>
      <Parameter type="Double" value="var_overlapJ" name="overlap_j"/>
      <Parameter type="Double" value="var_distance" name="distance"/>
      <Parameter type="String" value="TakeWallImage.xml" name="take_action"/>
      <Parameter type="String" value="var_picture" name="picture_action"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
