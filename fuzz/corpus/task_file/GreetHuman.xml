<Action name="Greet human" objectID="event" priority="0.7" lambda="0.2" time="3, 1" description="Reservation turns the camera to the person; then greets them aloud (§7.2.4)" version="1">
  <Plan>
    <Parameter type="String" value="Hello, nice to see you!" name="var_phrase" description="what to say"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="greet" category="any" id="1">
      <Parameter type="String" value="var_phrase" name="phrase"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
