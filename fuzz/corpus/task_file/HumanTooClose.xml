<ELheader name="Human too close" threshold="2.0" exeFilename="human_too_close" frequency="10" description="a person nearer than threshold [m]: track them instead of taking the picture (§7.2.5 step 3)">
  <RESPONSE command="addAction" filename="TrackHuman.xml" pool="ptu"/>
</ELheader>
