<ELheader name="Human too far" threshold="3.0" exeFilename="human_too_far" frequency="10" description="the person left: get ready for the next one (step 4b)">
  <RESPONSE command="rmEL" EL_ID="12"/>
  <RESPONSE command="addEL" filename="GreetTooClose.xml" EL_ID="10"/>
  <RESPONSE command="rmEL" EL_ID="11"/>
</ELheader>
