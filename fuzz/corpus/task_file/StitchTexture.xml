<Action name="Stitch texture" objectID="1" lambda="0.2" time="2, 1" description="Stitches the pictures of a wall segment and stores the texture in the world model (§7.2.2)" version="1">
  <Plan>
    <Parameter type="Integer" value="0" name="segment" description="world-model id of the wall segment"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="texture_stitch" category="any" id="1">
      <Parameter type="Integer" value="segment" name="segment"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
