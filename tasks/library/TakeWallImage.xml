<Action name="Take wall image" lambda="0.2" time="4, 2" description="At an image-taking location: sends a picture Action to the PTU pool and waits until it ran (§7.2.2)" version="1">
  <Plan>
    <Parameter type="String" value="WallPicture.xml" name="var_picture" description="the PTU Action to send"/>
    <Parameter type="Integer" value="0" name="segment" description="the wall segment"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="send_remote_action" category="any" id="1">
      <Parameter type="String" value="ptu" name="pool"/>
      <Parameter type="String" value="var_picture" name="filename"/>
      <Parameter type="String" value="monitored" name="mode"/>
      <Parameter type="Integer" value="segment" name="object"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
