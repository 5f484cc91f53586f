<Action name="Survey with parking" lambda="0.2" time="6, 1" description="Turns the camera left and right; paused, it parks the camera looking down (its pause routine, §5.7.2) and looks ahead again before it goes on (its continue routine)" version="1">
  <Plan>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="ptu_point" category="ptu" id="1" description="look left">
      <Parameter type="Double" value="0.8" name="pan"/>
      <Parameter type="Double" value="0" name="tilt"/>
    </SingleTask>
    <SingleTask name="ptu_point" category="ptu" id="2" description="look right">
      <Parameter type="Double" value="-0.8" name="pan"/>
      <Parameter type="Double" value="0" name="tilt"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="3"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
      <Connect From="2" FromPos="3" To="3" ToPos="1"/>
    </Connections>
    <workTasks>
      <WorkTask name="pause" description="the safe pause state: the camera parked, looking down">
        <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
        <SingleTask name="ptu_point" category="ptu" id="1">
          <Parameter type="Double" value="0" name="pan"/>
          <Parameter type="Double" value="-0.4" name="tilt"/>
        </SingleTask>
        <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
        <Connections>
          <Connect From="0" FromPos="3" To="1" ToPos="1"/>
          <Connect From="1" FromPos="3" To="2" ToPos="1"/>
        </Connections>
      </WorkTask>
      <WorkTask name="continue" description="look ahead again before the survey goes on">
        <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
        <SingleTask name="ptu_point" category="ptu" id="1">
          <Parameter type="Double" value="0" name="pan"/>
          <Parameter type="Double" value="0" name="tilt"/>
        </SingleTask>
        <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
        <Connections>
          <Connect From="0" FromPos="3" To="1" ToPos="1"/>
          <Connect From="1" FromPos="3" To="2" ToPos="1"/>
        </Connections>
      </WorkTask>
    </workTasks>
  </Plan>
</Action>
