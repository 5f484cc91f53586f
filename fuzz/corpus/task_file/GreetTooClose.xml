<ELheader name="Human too close" threshold="2.0" exeFilename="human_too_close" frequency="10" description="someone comes close: start watching whether they stop or leave (§7.2.5, greeting step 3)">
  <RESPONSE command="addEL" filename="GreetTooFar.xml" EL_ID="11"/>
  <RESPONSE command="addEL" filename="HumanStopped.xml" EL_ID="12"/>
  <RESPONSE command="rmEL" EL_ID="10"/>
</ELheader>
