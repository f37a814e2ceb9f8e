<scene version="3.0.0">
    <!-- Mitsuba's mask with a textured opacity: a card whose opacity is a checkerboard
         (0.15 and 0.85) over a diffuse BSDF, standing in front of the light's view of the
         back wall, and a sphere whose opacity is a bitmap (values 0.5 to 0.75) over a
         rough gold BSDF. Written for Weld's tests (tests/bsdf_plugins.rs): a floor, a
         back wall and a small ceiling light, 32 x 32 pixels. -->
    <integrator type="path"><integer name="max_depth" value="6"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 1.2, 4" target="0, 0.6, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="3"/><translate value="0, 0, -1.5"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3, 0.5, 0.7"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="90"/><translate value="0, 2.5, 0"/></transform>
        <emitter type="area"><rgb name="radiance" value="12, 11, 10"/></emitter>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.6"/><rotate y="1" angle="20"/><translate value="-0.6, 0.7, 0.2"/></transform>
        <bsdf type="twosided">
            <bsdf type="mask">
                <texture name="opacity" type="checkerboard">
                    <rgb name="color0" value="0.15"/><rgb name="color1" value="0.85"/>
                    <transform name="to_uv"><scale value="4"/></transform>
                </texture>
                <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.3, 0.2"/></bsdf>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="0.5, 0.5, -0.2"/><float name="radius" value="0.45"/>
        <bsdf type="mask">
            <texture name="opacity" type="bitmap"><string name="filename" value="height_bumps.pfm"/><boolean name="raw" value="true"/>
                <transform name="to_uv"><scale value="3"/></transform></texture>
            <bsdf type="roughconductor"><string name="material" value="Au"/><float name="alpha" value="0.2"/></bsdf>
        </bsdf>
    </shape>
</scene>
