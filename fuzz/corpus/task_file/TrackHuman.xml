<Action name="Track human" objectID="event" priority="1.5" lambda="0.2" time="2, 1" description="Keeps the camera on the person until &quot;human too far&quot; removes this Action (§7.2.5 step 4). An exception: its priority is above 1, so it outranks any ordinary Action whatever their times (the time term of eq. 5.1 is at most 1)" version="1">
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
