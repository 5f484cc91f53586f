<Action name="Track human" objectID="event" priority="0.9" lambda="0.2" time="10, 25" description="Keeps the camera on the person until &quot;human too far&quot; removes this Action (§7.2.5 step 4)" version="1">
  <ELstart>
    <ADD EL_ID="2" filename="HumanTooFar.xml"/>
  </ELstart>
  <ELfinal>
    <RM EL_ID="2"/>
  </ELfinal>
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="ptu_track" category="ptu" id="1">
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
