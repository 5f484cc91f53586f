<ELheader name="Human too far" threshold="3.0" exeFilename="human_too_far" frequency="10" description="the person is farther than threshold [m]: stop tracking them (§7.2.5 step 4)">
  <RESPONSE command="rmAction" comment="empty actionID: the Action that started this EL"/>
</ELheader>
