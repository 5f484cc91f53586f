<Action name="Update texture" objectID="event" priority="0.8" lambda="0.2" time="2, 1" description="Reservation points the PTU at the person; the picture is stored as their texture (§7.1.2)" version="1">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="take_picture" category="ptu" id="1">
      <Parameter type="Integer" value="0" name="texture_of"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
