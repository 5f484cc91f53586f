<Action name="Look around" lambda="0.2" time="3, 1" description="Turns the PTU to a random direction and takes a picture for the object search agent (§7.1.2)" version="1">
  <Plan>
    <Parameter type="Double" value="1.7" name="var_maxPan" description="largest pan either way [rad]; the PTU turns ±1.745 rad (±100°), and a point beyond fails"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="ptu_point_random" category="ptu" id="1">
      <Parameter type="Double" value="var_maxPan" name="max_pan"/>
    </SingleTask>
    <SingleTask name="take_picture" category="ptu" id="2">
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="3"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
      <Connect From="2" FromPos="3" To="3" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
