<Action name="Point arm at" objectID="event" lambda="0.2" time="3, 1" description="Points MARY's arm at the object an EL found (the reservation points it there), holds it on the object a moment as the base drives, then folds the arm up again (§5.1: the arm is a Resource of its own)" version="1">
  <Plan>
    <Parameter type="Double" value="3" name="var_hold" description="how long the arm keeps pointing [s]"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="sleep" category="any" id="1">
      <Parameter type="Double" value="var_hold" name="sleepTime"/>
    </SingleTask>
    <SingleTask name="arm_point_object" category="arm" id="2" description="again: the base has moved since the reservation">
    </SingleTask>
    <SingleTask name="arm_move" category="arm" id="3" description="fold up">
      <Parameter type="String" value="0,0,0,0,0,0,0" name="joints"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="4"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
      <Connect From="2" FromPos="3" To="3" ToPos="1"/>
      <Connect From="3" FromPos="3" To="4" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
