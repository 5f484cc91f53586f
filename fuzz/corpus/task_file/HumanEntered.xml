<ELheader name="Human entered" threshold="0.7" exeFilename="human_entered" frequency="5" description="a person appears with existence above threshold: photograph them">
  <RESPONSE command="addAction" filename="UpdateTexture.xml" pool="ptu"/>
</ELheader>
