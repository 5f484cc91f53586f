<ELheader name="Human stopped" threshold="1.0" exeFilename="human_stopped" frequency="10" description="the person stands still by the robot for threshold [s]: greet them (step 4a)">
  <RESPONSE command="addAction" filename="GreetHuman.xml" pool="ptu"/>
  <RESPONSE command="rmEL" EL_ID="12"/>
</ELheader>
