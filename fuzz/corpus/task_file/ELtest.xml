<ELheader name="Random test" threshold="0.9" exeFilename="random_test" frequency="1" description="the test EL of appendix B: fires at random and adds a Sleep">
  <RESPONSE command="addAction" filename="Sleep.xml"/>
</ELheader>
