<Action name="Random goto" lambda="0.2" time="0, 0" description="Drives the base to one of the named free places of the world (§7.2.1)" version="1">
  <Plan>
    <Parameter type="String" value="" name="var_places" description="comma-separated place names; empty: every named place"/>
    <SingleTask name="STARTSTATE" category="FlowControl" id="0"/>
    <SingleTask name="random_goto" category="base" id="1">
      <Parameter type="String" value="var_places" name="places"/>
    </SingleTask>
    <SingleTask name="FINALSTATE" category="FlowControl" id="2"/>
    <Connections>
      <Connect From="0" FromPos="3" To="1" ToPos="1"/>
      <Connect From="1" FromPos="3" To="2" ToPos="1"/>
    </Connections>
  </Plan>
</Action>
