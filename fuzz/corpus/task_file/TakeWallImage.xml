<Action name="Take wall image" sigma="0.01, 0.01, 0.0025" lambda="0.2" time="4, 2" description="At an image-taking location (given when texture_image_poses adds it): sends a picture Action to the PTU pool and waits until it ran (§7.2.2)" version="1">
  <Plan>
    <Parameter type="String" value="WallPicture.xml" name="var_picture" description="the PTU Action to send"/>
    <Parameter type="Integer" value="0" name="segment" description="the wall segment"/>
    <Parameter type="String" value="" name="var_remote_params" description="the picture Action's values: segment, index, centre"/>
    <Parameter type="String" value="0, 0, 1" name="var_remote_location" description="where the PTU reserves: pan, tilt, zoom"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="send_remote_action" category="any" id="1">
      <Parameter type="String" value="ptu" name="pool"/>
      <Parameter type="String" value="var_picture" name="filename"/>
      <Parameter type="String" value="monitored" name="mode"/>
      <Parameter type="String" value="var_remote_location" name="location"/>
      <Parameter type="String" value="var_remote_params" name="params"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
