<Action name="Sleep" objectID="1" lambda="0.1" time="5, 1" description="Sleeps for var_sleepTime seconds; the robot itself is the target, so no Resource moves" version="1">
  <Plan>
    <Parameter type="Double" value="1.0" name="var_sleepTime" description="time to sleep [s]"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="sleep" category="any" id="1">
      <Parameter type="Double" value="var_sleepTime" name="sleepTime"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
